"""The server's own latency per route, from its Prometheus histogram (`GET /metrics`).

Why: the load generator shares the 2 cores with the servers, so its send → response times
include its own event-loop lag (tens of ms at p95 under load). The server's histogram times
a request from its arrival in the app to its answer, across all API processes; it misses the
time a request waits in the kernel before an API process reads it, so the two figures bracket
what a participant on another machine would see.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass

import httpx
from prometheus_client.parser import text_string_to_metric_families

HISTOGRAM = "natprog_http_request_duration_seconds"
Buckets = dict[tuple[str, str], dict[float, float]]  # (method, route) → upper bound → count


def scrape(base: str, token: str) -> Buckets:
    """Cumulative bucket counts per (method, route), all status classes together."""
    text = httpx.get(
        f"{base}/metrics", headers={"Authorization": f"Bearer {token}"}, timeout=30
    ).text
    out: Buckets = defaultdict(lambda: defaultdict(float))
    for family in text_string_to_metric_families(text):
        if family.name != HISTOGRAM:
            continue
        for sample in family.samples:
            if sample.name.endswith("_bucket"):
                key = (sample.labels["method"], sample.labels["route"])
                out[key][float(sample.labels["le"])] += sample.value
    return out


@dataclass
class RouteLatency:
    endpoint: str
    n: int
    under_100ms: float  # share of requests answered within 100 ms
    p50: float  # seconds, interpolated within the bucket (as PromQL histogram_quantile)
    p95: float


def quantile(q: float, buckets: dict[float, float]) -> float:
    bounds = sorted(buckets)
    total = buckets[bounds[-1]]
    rank, lower, below = q * total, 0.0, 0.0
    for bound in bounds:
        count = buckets[bound]
        if count >= rank:
            if bound == float("inf"):
                return lower
            return lower + (bound - lower) * (rank - below) / max(count - below, 1e-12)
        lower, below = bound, count
    return lower


def latencies(before: Buckets, after: Buckets) -> list[RouteLatency]:
    """Per route, the requests answered between the two scrapes."""
    rows = []
    for key, buckets in sorted(after.items()):
        diff = {b: c - before.get(key, {}).get(b, 0.0) for b, c in buckets.items()}
        n = diff.get(float("inf"), 0.0)
        if n <= 0:
            continue
        rows.append(
            RouteLatency(
                f"{key[0]} {key[1]}",
                int(n),
                diff.get(0.1, 0.0) / n,
                quantile(0.5, diff),
                quantile(0.95, diff),
            )
        )
    return rows
