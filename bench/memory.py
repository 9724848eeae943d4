"""Peak memory of a fresh planner process with a 1,000-entry library.

Why: the study server runs searches in worker processes (DESIGN.md §7), several per machine,
and the planner package is meant to stay free of torch so that a worker starts in
milliseconds and stays small. The issue's target is a peak RSS under 150 MB for a process
that loads a 1,000-entry library and runs a few solves.

The parent teaches an NP and a DS library of at least 1,000 entries each (the curricula of
the 8 leaf items, book after book, see common.teacher_library) and saves them as JSON. A
fresh child process (`memory.py --child …`) then loads one with load_library, as a worker
would, and runs one of two workloads:

- "a few solves": each of the 8 leaves under the newest book of the library, then under the
  oldest book — 16 solves, naive proposer, the study's max_len 5, timeout 10 s. The leaves
  taught last are still in the naive beam and are found at once; the others are not, and
  their searches run to the end of max_len 5 and fail;
- "long search": one search that runs for seconds (bread under book(0, 0.5) at max_len 7,
  timeout 10 s), to show how memory grows with the length of a search.

The child reports its peak RSS (getrusage ru_maxrss), its RSS after the imports and after
loading, the time to import and to load, and whether torch, sentence_transformers, numpy or
natprog.embeddings were imported.
"""

from __future__ import annotations

import time

T_PROCESS = time.perf_counter()

import argparse  # noqa: E402 - the import time of the planner is part of what is measured
import json  # noqa: E402
import resource  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

from common import (  # noqa: E402
    BENCH_DIR,
    SYSTEMS,
    Report,
    fmt,
    progress,
    teacher_library,
)
from natprog.craftlite import EMPTY, LEAF_ITEMS, book, hint_for  # noqa: E402
from natprog.planning.search import solve  # noqa: E402
from natprog.systems import load_library, save_library  # noqa: E402

T_IMPORTED = time.perf_counter()

MIN_ENTRIES = 1000
R = 0.5
TIMEOUT = 10.0
LONG_QUERY = ("bread", (0, 0.5), 7)  # goal, book, max_len
TARGET_MB = 150.0
WATCHED_MODULES = ("torch", "sentence_transformers", "transformers", "numpy", "natprog.embeddings")


def _rss_mb() -> float:
    """Current resident set size, from /proc (psutil is not imported: it costs memory too)."""
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    return pages * resource.getpagesize() / 2**20


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux


def child(system: str, path: Path, workload: str, last_seed: int) -> None:
    """Load the library, run the workload, print one JSON line with the measurements."""
    rss_imported = _rss_mb()
    t0 = time.perf_counter()
    library = load_library(path, system)
    load_seconds = time.perf_counter() - t0
    rss_loaded = _rss_mb()
    solves = []
    if workload == "few":
        asks = [(book(last_seed, R), leaf, 5) for leaf in LEAF_ITEMS]
        asks += [(book(0, R), leaf, 5) for leaf in LEAF_ITEMS]
    else:
        goal, (seed, r), max_len = LONG_QUERY
        asks = [(book(seed, r), goal, max_len)]
    for the_book, goal, max_len in asks:
        res = solve(
            library,
            the_book,
            EMPTY,
            goal,
            hint_for(the_book, goal),
            proposer="naive",
            timeout=TIMEOUT,
            max_len=max_len,
        )
        solves.append((goal, the_book.seed, max_len, res.status, round(res.seconds, 4)))
    print(
        json.dumps(
            {
                "system": system,
                "workload": workload,
                "entries": len(library),
                "import_seconds": T_IMPORTED - T_PROCESS,
                "load_seconds": load_seconds,
                "rss_imported_mb": rss_imported,
                "rss_loaded_mb": rss_loaded,
                "rss_end_mb": _rss_mb(),
                "peak_mb": _peak_mb(),
                "modules": {m: m in sys.modules for m in WATCHED_MODULES},
                "solves": solves,
            }
        )
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--child", nargs=4, metavar=("SYSTEM", "PATH", "WORKLOAD", "LAST_SEED"))
    args = parser.parse_args()
    if args.child:
        system, path, workload, last_seed = args.child
        child(system, Path(path), workload, int(last_seed))
        return

    t_start = time.perf_counter()
    report = Report("memory", "6. Memory of a fresh planner process", __doc__ or "")
    runs = []
    with tempfile.TemporaryDirectory() as tmp, progress() as bar:
        task = bar.add_task("child processes", total=2 * len(SYSTEMS))
        for system in SYSTEMS:
            library, seeds = teacher_library(system, MIN_ENTRIES, R)
            path = Path(tmp) / f"{system}.json"
            save_library(library, path)
            for workload in ("few", "long"):
                t0 = time.perf_counter()
                out = subprocess.run(
                    [
                        sys.executable,
                        str(BENCH_DIR / "memory.py"),
                        "--child",
                        system,
                        str(path),
                        workload,
                        str(seeds[-1]),
                    ],
                    capture_output=True,
                    text=True,
                    check=True,
                )
                run = json.loads(out.stdout.strip().splitlines()[-1])
                run["wall_seconds"] = time.perf_counter() - t0
                run["file_kb"] = path.stat().st_size / 1024
                runs.append(run)
                bar.advance(task)

    labels = {"few": "load + 16 solves (max_len 5)", "long": "load + one long search"}
    rows = []
    for run in runs:
        statuses = ", ".join(sorted({s[3] for s in run["solves"]}))
        seconds = sum(s[4] for s in run["solves"])
        rows.append(
            (
                run["system"].upper(),
                labels[run["workload"]],
                run["entries"],
                f"{run['file_kb']:.0f} kB",
                f"{run['import_seconds'] * 1000:.0f} ms",
                f"{run['load_seconds'] * 1000:.0f} ms",
                fmt(run["rss_imported_mb"], 1),
                fmt(run["rss_loaded_mb"], 1),
                f"{len(run['solves'])} ({statuses}), {seconds:.2f} s",
                f"**{run['peak_mb']:.1f}**",
            )
        )
        imported = [m for m, on in run["modules"].items() if on]
        report.target(
            f"peak RSS, {run['system'].upper()}, {labels[run['workload']]}",
            f"{run['peak_mb']:.1f} MB",
            f"< {TARGET_MB:.0f} MB",
            run["peak_mb"] < TARGET_MB,
        )
        report.target(
            f"torch not imported ({run['system'].upper()}, {run['workload']})",
            "not imported" if not run["modules"]["torch"] else "IMPORTED",
            "not imported",
            not run["modules"]["torch"],
        )
        if imported:
            report.note(f"{run['system']} / {run['workload']}: imported {', '.join(imported)}.")
    report.table(
        "Fresh child process (MB are MiB of resident memory)",
        (
            "system",
            "workload",
            "entries",
            "JSON",
            "import",
            "load",
            "RSS after import",
            "RSS after load",
            "solves",
            "peak RSS",
        ),
        rows,
    )
    long_runs = [r for r in runs if r["workload"] == "long"]
    report.note(
        "Long search: "
        + "; ".join(
            f"{r['system'].upper()} {r['solves'][0][0]} under book{LONG_QUERY[1]} at max_len "
            f"{LONG_QUERY[2]}: {r['solves'][0][3]} after {r['solves'][0][4]:.2f} s"
            for r in long_runs
        )
        + "."
    )
    report.data = {"runs": runs}
    report.save(time.perf_counter() - t_start)


if __name__ == "__main__":
    main()
