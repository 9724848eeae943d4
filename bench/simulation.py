"""Wall time of the paper's full simulated study on this machine.

Why: `natprog simulate --paper` (3 values of r × 5 batches × 20 generations × DS and NP, plus
the propose experiment: NP naive vs distance, 5 batches × 10 generations) is what a
researcher runs to check the simulation result; the issue's target is under 15 minutes on a
2-core machine. It runs the real command, in a fresh process with 2 worker processes, and
also checks that a second run of a small design gives a byte-identical sessions.csv.
"""

from __future__ import annotations

import argparse
import csv
import subprocess
import tempfile
import time
from pathlib import Path

from common import REPO_DIR, Report

NATPROG = REPO_DIR / ".venv" / "bin" / "natprog"
TARGET_SECONDS = 15 * 60


def simulate(args: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run([str(NATPROG), "simulate", *args], check=True, cwd=REPO_DIR)
    return time.perf_counter() - t0


def sessions(path: Path) -> int:
    with path.open() as f:
        return sum(1 for _ in csv.DictReader(f))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a small design only")
    args = parser.parse_args()
    report = Report("simulation", "Simulated study: wall time", __doc__.split("\n\n", 1)[1])
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        small = ["--r", "0.5", "--batches", "2", "--generations", "3", "--workers", "2"]
        simulate([*small, "--out", str(out / "a")])
        simulate([*small, "--out", str(out / "b")])
        same = (out / "a" / "sessions.csv").read_bytes() == (
            out / "b" / "sessions.csv"
        ).read_bytes()
        report.target("same command twice: sessions.csv byte-identical", str(same), "yes", same)
        if not args.quick:
            wall = simulate(["--paper", "--workers", "2", "--out", str(out / "paper")])
            n = sessions(out / "paper" / "main" / "sessions.csv")
            n += sessions(out / "paper" / "propose" / "sessions.csv")
            report.target(
                "`natprog simulate --paper --workers 2`: wall time",
                f"{wall / 60:.1f} min ({n} sessions)",
                "< 15 min",
                wall < TARGET_SECONDS,
            )
            report.target("sessions simulated per second", f"{n / wall:.2f}", "—", None)
            report.data.update(wall_seconds=wall, sessions=n)
    report.save(time.perf_counter() - t0)


if __name__ == "__main__":
    main()
