"""Each request's latency on the wire: from its first packet reaching the API's port to the
last packet of its answer, as the kernel stamped them on the loopback interface (tcpdump).

Why: the load generator shares the machine's two cores with the servers. Its own clock reads
an answer only when its event loop gets to it, and that loop lags (p95 25–50 ms under the
200-participant load), so the client's figures include the load generator's own queueing.
The app's histogram (`server_latency`) starts when the app sees a request, so it misses the
time the request waits for an API process's event loop. The wire figure has neither fault: it
is what a participant's browser on another machine waits for, less the network.

Needs tcpdump (Debian's package) and the right to capture (root, or CAP_NET_RAW); without
them the load test says so and reports the other two clocks only.
"""

from __future__ import annotations

import re
import shutil
import signal
import struct
import subprocess
import time
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

LINK_HEADER = {1: 14, 113: 16, 0: 4}  # Ethernet (Linux lo), Linux cooked, BSD loopback
METHODS = (b"GET ", b"POST", b"PUT ", b"DELE", b"PATC", b"HEAD")


@dataclass
class WireLatencies:
    by_endpoint: dict[str, list[float]] = field(default_factory=dict)  # seconds
    dropped: int = 0  # packets the kernel dropped (tcpdump's count): figures incomplete if > 0
    unmatched: int = 0  # requests whose answer the capture did not hold


class Capture:
    """tcpdump on the loopback for one TCP port, for the length of a `with` block."""

    def __init__(self, port: int, path: Path) -> None:
        self.port, self.path = port, path
        self.proc: subprocess.Popen[str] | None = None
        self.dropped = 0
        self.problem = ""

    @staticmethod
    def available() -> str | None:
        """Why a capture cannot run here, or None."""
        if shutil.which("tcpdump") is None:
            return "tcpdump is not installed (apt-get install -y tcpdump)"
        return None

    def __enter__(self) -> Capture:
        self.proc = subprocess.Popen(
            # -s 256: the request line and headers are enough; -B: a larger kernel buffer,
            # so that bursts are not dropped; -U: write each packet as it comes.
            ["tcpdump", "-i", "lo", "-s", "256", "-B", "32768", "-U", "-w", str(self.path)]
            + ["tcp", "port", str(self.port)],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        assert self.proc.stderr is not None
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:  # "listening on lo, …" once it captures
            line = self.proc.stderr.readline()
            if "listening on" in line:
                return self
            if not line and self.proc.poll() is not None:
                break
        self.problem = f"tcpdump did not start: {self.proc.stderr.read()[-300:]}"
        return self

    def __exit__(self, *exc: object) -> None:
        assert self.proc is not None and self.proc.stderr is not None
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        _, err = self.proc.communicate(timeout=30)
        found = re.search(r"(\d+) packets? dropped by kernel", err or "")
        self.dropped = int(found[1]) if found else 0


def read(path: Path, port: int, templates: list[str]) -> WireLatencies:
    """Per endpoint template ("POST /api/session/jobs/{id}/cancel"), each request's time from
    its first packet to the last packet of its answer. HTTP/1.1 without pipelining: on one
    connection an answer ends before the next request starts."""
    data = path.read_bytes()
    nano = struct.unpack("<I", data[:4])[0] == 0xA1B23C4D
    skip = LINK_HEADER.get(struct.unpack("<I", data[20:24])[0], 14)
    match = _matcher(templates)
    open_: dict[int, tuple[float, str, float | None]] = {}  # client port → start, endpoint, last
    out = WireLatencies()
    found: dict[str, list[float]] = defaultdict(list)

    def close(client: int) -> None:
        start, endpoint, last = open_.pop(client)
        if last is None:
            out.unmatched += 1
        elif endpoint:
            found[endpoint].append(last - start)

    offset = 24
    while offset + 16 <= len(data):
        sec, frac, length, _ = struct.unpack("<IIII", data[offset : offset + 16])
        packet = data[offset + 16 : offset + 16 + length]
        offset += 16 + length
        stamp = sec + frac / (1e9 if nano else 1e6)
        ip = packet[skip:]
        if len(ip) < 20 or ip[0] >> 4 != 4:
            continue
        tcp = ip[(ip[0] & 15) * 4 :]
        source, dest = struct.unpack(">HH", tcp[:4])
        payload = tcp[(tcp[12] >> 4) * 4 :]
        if not payload:
            continue
        if dest == port and payload[:4] in METHODS:
            if source in open_:
                close(source)
            line = payload.split(b"\r\n", 1)[0].decode("latin-1").split(" ")
            target = line[1].split("?", 1)[0] if len(line) > 1 else ""
            open_[source] = (stamp, match(f"{line[0]} {target}"), None)
        elif source == port and dest in open_:
            start, endpoint, _ = open_[dest]
            open_[dest] = (start, endpoint, stamp)
    for client in list(open_):
        close(client)
    out.by_endpoint = dict(found)
    return out


def _matcher(templates: list[str]) -> Callable[[str], str]:
    """The template a raw "METHOD /path" belongs to ('' if none): `{…}` matches one segment."""
    compiled = [
        (re.compile("^" + re.sub(r"\\\{[^}]*\\\}", "[^/]+", re.escape(t)) + "$"), t)
        for t in sorted(templates, key=lambda t: t.count("{"))  # literal paths first
    ]

    def match(raw: str) -> str:
        return next((t for rx, t in compiled if rx.match(raw)), "")

    return match
