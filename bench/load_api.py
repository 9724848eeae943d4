"""The study server under load: simulated participants over real HTTP, on SQLite and Postgres.

Why: a Prolific study fills up in minutes, so 50 people may be in a session at once, each
page polling its state every second while they run programs and searches. The issue's
targets: no errors at all, p95 under 100 ms for every endpoint that does not wait for the
planner (and none does: searches are jobs, submitted and polled), and a cancel that the
participant sees take effect within 100 ms (p99). Unit tests cannot show this: they run one
request at a time in-process; this starts the real server (`natprog serve --migrate`, its
uvicorn, its worker pool) as a subprocess on a fresh database and talks to it over loopback.

What runs, per database:

- the server, with NATPROG_WORKERS=2 and the embedding model off (NATPROG_EMBEDDINGS=0, the
  naive proposer; `--embeddings` turns it on with the distance proposer);
- an experiment with conditions dp, ds, np and ceil(n / 3) batches, so every participant gets
  a slot; participants arrive over the first few seconds, read the consent and instructions
  pages, start the task, and then until their time is up (every session lasts as long, so
  the ends are as staggered as the arrivals): behave as the participant app does — it
  reads GET /api/session once when it loads and then only after a search ends or when the
  page becomes visible again (a look at another tab every 1-3 minutes), since every other
  answer carries the view; a heartbeat every 20 s; a pause in editing every 6-10 s, with the
  workspace saved 1 s after it and a workspace_change event 3 s after it (when the server
  has that endpoint); the recipe book opened now and then; and
  - dp: run programs — valid ones (a 3-action item, a whole goal from raw materials, a macro
    they taught), programs that fail when run (craft with empty slots, a wrong recipe) and
    ones that do not parse (an unknown item: 422, expected);
  - ds/np: submit a search for an item of their recipe book (a 3-action item whose inputs are
    raw; sometimes a harder 6–9-action one), poll it until it is final (at the job view's
    `poll_after_ms` when it gives one, as the app does; else every 250 ms), read the session
    again, and
    sometimes cancel it 0–100 ms after submitting (these searches take milliseconds, so such
    cancels mostly find the job finished or still queued);
- a few "cancel probes" among the n participants, in a second experiment (np, r = 0, so every
  book is the all-A book): their chain's library is seeded, straight into the database this
  script created, with the "explosive" library of backend/tests/libraries.py, whose searches
  run until their timeout. A probe submits such a search, cancels it 50 ms – 1 s later, and
  polls every 10 ms until it reads "cancelled": the participant's Cancel button on a search
  that is really running. The measured latency runs from sending the cancel POST to receiving
  the poll that shows "cancelled", so it includes up to one poll interval and one poll's round
  trip; the server's own figure (event job_cancel_requested → event job_finished, both stamped
  by the server) is reported next to it.

Then, unless --no-burst, an arrival burst, as when a study is published: n new participants
(a third experiment) start at the same instant and each goes straight from entry through the
consent and instructions into the task (enter, GET /api/session, two phase changes, a
heartbeat; no reading time), so about n requests are in flight at once. Its figures and errors
are reported separately from the steady phase's.

Latency is measured by the client (send → response received) per method and route template.
The client is one asyncio process on the same machine, so its figures include its own
scheduling delays: the event loop's lag is reported too. An error is any 5xx, any 4xx that the
request did not expect, any connection error or timeout. The RSS of the API process and of
each worker (psutil: the server's child processes) is sampled every 0.5 s; CPU time is
reported for them, for the Postgres backends of the run's database, for this client and for
the whole machine, which is shared with other work: without that, latencies mean little.

The parts, in bench/loadtest/: settings (the pace and caps), server (`natprog serve` on a
fresh database), metrics (what is measured), participant (one simulated participant),
scenario (a whole run and the burst), report (tables, targets, the results files).

Run: .venv/bin/python bench/load_api.py [--db sqlite|postgres|both] [--participants 50]
     [--seconds 60]
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path

from loadtest.report import section, write_json, write_results
from loadtest.scenario import run_one
from loadtest.settings import ARRIVAL_SPREAD, NATPROG


def _interrupt(_signum: int, _frame: object) -> None:
    """SIGTERM behaves as Ctrl-C (asyncio's handler cancels the run; outside it, a
    KeyboardInterrupt), so it unwinds through the `finally`s that stop the server."""
    signal.raise_signal(signal.SIGINT)


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--db", choices=("sqlite", "postgres", "both"), default="both")
    parser.add_argument("--participants", type=int, default=50)
    parser.add_argument(
        "--seconds",
        type=float,
        default=60.0,
        help="how long participants interact (each run also needs ~10–40 s "
        "for start-up, finishing and shutdown)",
    )
    parser.add_argument(
        "--probes", type=int, default=4, help="how many of the participants are cancel probes"
    )
    parser.add_argument(
        "--arrival-spread",
        type=float,
        default=ARRIVAL_SPREAD,
        help="participants arrive uniformly over this many seconds at the start",
    )
    parser.add_argument("--workers", type=int, default=2, help="NATPROG_WORKERS")
    parser.add_argument(
        "--embeddings",
        action="store_true",
        help="NATPROG_EMBEDDINGS=1 and the distance proposer (loads the model)",
    )
    parser.add_argument(
        "--burst",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="after the steady phase, n new participants arriving at once",
    )
    parser.add_argument("--no-write", action="store_true", help="do not write the results file")
    parser.add_argument("--json", type=Path, help="also write the raw figures to this file")
    parser.add_argument(
        "--keep-logs", type=Path, metavar="DIR", help="copy each server's log into DIR"
    )
    args = parser.parse_args()
    if not 1 <= args.participants <= 500 or not 1 <= args.seconds <= 600:
        parser.error("--participants must be within 1–500 and --seconds within 1–600")
    if not 0 <= args.arrival_spread < args.seconds:
        parser.error("--arrival-spread must be shorter than --seconds (a session lasts the rest)")
    if not NATPROG.exists():
        parser.error(f"{NATPROG} not found: run `make` (or install the backend) first")
    signal.signal(signal.SIGTERM, _interrupt)
    # Ctrl-C must reach the clean-up even when started in the background of a script, where
    # SIGINT is inherited as ignored.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    kinds = ["sqlite", "postgres"] if args.db == "both" else [args.db]
    t0 = time.perf_counter()
    outcomes = []
    try:
        for kind in kinds:
            outcome = run_one(kind, args)
            print(f"[{kind}] done in {outcome.seconds:.0f} s", flush=True)
            section(outcome, args, echo=True)
            outcomes.append(outcome)
    except KeyboardInterrupt:
        print("interrupted: the server was stopped and its database removed", file=sys.stderr)
        raise SystemExit(130) from None
    if args.json:
        write_json(outcomes, args.json)
    if not args.no_write:
        path = write_results(outcomes, args, time.perf_counter() - t0, __doc__ or "")
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
