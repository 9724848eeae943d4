"""Helpers shared by the benchmarks: libraries built by curricula, statistics, machine facts,
tables and result files.

Kept in one module so that every benchmark builds its libraries, computes its percentiles and
writes its results the same way; the figures of different scripts are then comparable.

This module is imported by `memory.py`'s child process, whose peak RSS is the figure being
measured, so it imports nothing heavy at module level: rich (tables, progress bars) is
imported inside the functions that use it, and numpy not at all.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import platform
import subprocess
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

from natprog.craftlite import (
    CRAFT,
    EMPTY,
    LEAF_ITEMS,
    RAW,
    RecipeBook,
    State,
    book,
    curriculum,
    hint_for,
    item_id,
)
from natprog.planning.search import MAX_LEN, solve
from natprog.systems import DSLibrary, NPLibrary, PlanNode

if TYPE_CHECKING:
    from rich.progress import Progress

Library = NPLibrary | DSLibrary
Row = Sequence[object]

BENCH_DIR = Path(__file__).resolve().parent
REPO_DIR = BENCH_DIR.parent
RESULTS_DIR = BENCH_DIR / "results"
SYSTEMS: tuple[str, ...] = ("np", "ds")


# -- libraries ----------------------------------------------------------------------------
def new_library(system: str) -> Library:
    """An empty NP or DS library (the two systems the planner serves)."""
    if system == "np":
        return NPLibrary()
    if system == "ds":
        return DSLibrary()
    raise ValueError(f"unknown system {system!r} (the planner serves np and ds)")


@dataclass(frozen=True)
class Learnt:
    """One curriculum step: the item asked for, what the planner returned, what was learnt."""

    system: str
    seed: int | None
    r: float | None
    leaf: str
    item: str
    status: str
    seconds: float
    expansions: int
    actions: int
    min_actions: int
    library_size: int  # after learning


def curriculum_steps(the_book: RecipeBook, leaves: Iterable[str]) -> list[tuple[str, str]]:
    """`(leaf, item)` for every item of every leaf's curriculum, in the order they are asked."""
    return [(leaf, item) for leaf in leaves for item in curriculum(the_book, leaf)]


def learn_curricula(
    library: Library,
    the_book: RecipeBook,
    leaves: Iterable[str],
    *,
    proposer: str = "naive",
    timeout: float = 30.0,
    max_len: int = MAX_LEN,
    on_step: Callable[[Learnt], None] | None = None,
) -> list[Learnt]:
    """Teach `library` bottom-up: solve each curriculum item in turn, learn every success.

    This is how a knowledgeable participant would grow a library (DESIGN.md §5): ask for the
    inputs of an item before the item, with the hint the book implies. The planner runs with
    the study's settings (max_len 5); failures are recorded, not learnt.
    """
    system = "np" if isinstance(library, NPLibrary) else "ds"
    out: list[Learnt] = []
    for leaf, item in curriculum_steps(the_book, leaves):
        res = solve(
            library,
            the_book,
            EMPTY,
            item,
            hint_for(the_book, item),
            proposer=proposer,
            timeout=timeout,
            max_len=max_len,
        )
        if res.solved:
            library.learn(res.tree, {"bench": "curriculum"})  # type: ignore[arg-type]
        step = Learnt(
            system=system,
            seed=the_book.seed,
            r=the_book.r,
            leaf=leaf,
            item=item,
            status=res.status,
            seconds=res.seconds,
            expansions=res.expansions,
            actions=len(res.action_codes),
            min_actions=the_book.min_actions(item),
            library_size=len(library),
        )
        out.append(step)
        if on_step is not None:
            on_step(step)
    return out


def teacher_tree(the_book: RecipeBook, item: str) -> PlanNode:
    """The plan a teacher would give for `item`: its crafting tree, each node worded by hint_for.

    Every crafted input is a sub-problem solved first, then both inputs go into the slots and
    are crafted — exactly the shape of the plans the planner finds for curriculum items.
    """
    a, b = the_book.recipe(item)
    steps: list[int | PlanNode] = [teacher_tree(the_book, x) for x in (a, b) if x not in RAW]
    steps += [item_id(a), item_id(b), CRAFT]
    return PlanNode(item, hint_for(the_book, item), steps)


def teacher_library(system: str, min_entries: int, r: float = 0.5) -> tuple[Library, list[int]]:
    """A library of at least `min_entries`, taught curricula of all 8 leaves, book after book.

    Building a 1,000-entry library by search takes minutes (each search gets slower as the
    library grows), so large libraries are taught directly: NP learns each teacher tree with
    `NPLibrary.learn` (every height-2 subtree, as after a search), DS adds one program per
    curriculum item whose crafted inputs are calls of the programs taught just before it.
    Returns the library and the seeds of the books used (book(seed, r), seeds 0, 1, …).
    """
    library = new_library(system)
    seeds: list[int] = []
    while len(library) < min_entries:
        seed = len(seeds)
        seeds.append(seed)
        the_book = book(seed, r)
        latest: dict[str, int] = {}  # DS: the newest program of each item under this book
        for _leaf, item in curriculum_steps(the_book, LEAF_ITEMS):
            tree = teacher_tree(the_book, item)
            if isinstance(library, NPLibrary):
                library.learn(tree, {"bench": "teacher"})
            else:
                steps = [
                    PlanNode(s.goal, s.hint, [], entry=latest[s.goal])
                    if isinstance(s, PlanNode)
                    else s
                    for s in tree.steps
                ]
                latest[item] = library.learn(
                    PlanNode(item, tree.hint, steps), {"bench": "teacher"}
                )[0]
    return library, seeds


def bench_args(doc: str | None, quick_help: str) -> argparse.Namespace:
    """The options every planner benchmark takes: --quick (a smoke test) and --no-embeddings."""
    parser = argparse.ArgumentParser(description=(doc or "").splitlines()[0])
    parser.add_argument("--quick", action="store_true", help=quick_help)
    parser.add_argument("--no-embeddings", action="store_true", help="naive proposer only")
    return parser.parse_args()


def load_embedder(disabled: bool = False) -> tuple[Any, str]:
    """natprog.embeddings' process-wide embedder with its model loaded, or None and why not;
    the note says how long the load took (never part of a timed figure).

    Imported here, not at module level: it brings numpy and, once loaded, torch.
    """
    if disabled:
        return None, "disabled (--no-embeddings)"
    t0 = time.perf_counter()
    try:
        from natprog.embeddings import default_embedder
    except ImportError as err:
        return None, f"natprog.embeddings is not importable ({err})"
    try:
        embedder = default_embedder()
        embedder.model  # noqa: B018 - loads the model now, outside the timed region
    except Exception as err:  # the model package may be missing or broken on this machine
        return None, f"the embedding model could not be loaded ({err})"
    seconds = time.perf_counter() - t0
    return (
        embedder,
        f"natprog.embeddings (all-MiniLM-L6-v2), model loaded in {seconds:.1f} s (not counted)",
    )


# -- timing -------------------------------------------------------------------------------
def timed(
    fn: Callable[[], Any], *, min_total: float = 0.02, max_reps: int = 15
) -> tuple[Any, float]:
    """Run `fn` once, and again while the runs add up to less than `min_total` seconds.

    Returns the last result and the median wall time of the runs. A single run of a query that
    takes tens of microseconds is at the mercy of one scheduler tick or one garbage
    collection; the median of a few runs is not, and slow queries still run only once.
    """
    times: list[float] = []
    result = None
    while True:
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
        if sum(times) >= min_total or len(times) >= max_reps:
            return result, percentile(times, 50)


# -- statistics ---------------------------------------------------------------------------
def percentile(values: Sequence[float], q: float) -> float:
    """The q-th percentile (0–100) with linear interpolation (numpy's default), NaN if empty."""
    if not values:
        return math.nan
    xs = sorted(values)
    pos = (len(xs) - 1) * q / 100.0
    lo = math.floor(pos)
    hi = min(lo + 1, len(xs) - 1)
    return xs[lo] + (xs[hi] - xs[lo]) * (pos - lo)


def summary(values: Sequence[float]) -> dict[str, float]:
    """n, min, median, p95, p99, max and mean of a sample."""
    n = len(values)
    return {
        "n": n,
        "min": min(values) if n else math.nan,
        "p50": percentile(values, 50),
        "p95": percentile(values, 95),
        "p99": percentile(values, 99),
        "max": max(values) if n else math.nan,
        "mean": sum(values) / n if n else math.nan,
    }


def ms(seconds: float) -> str:
    """Seconds written as milliseconds with a precision that suits the magnitude."""
    if math.isnan(seconds):
        return "–"
    v = seconds * 1000.0
    if abs(v) >= 100:
        return f"{v:.0f} ms"
    if abs(v) >= 1:
        return f"{v:.1f} ms"
    return f"{v:.3f} ms"


def fmt(x: float, digits: int = 2) -> str:
    return "–" if math.isnan(x) else f"{x:.{digits}f}"


def met(ok: bool | None) -> str:
    return "n/a" if ok is None else ("yes" if ok else "**no**")


# -- machine and run facts ----------------------------------------------------------------
def _command_output(args: list[str]) -> str:
    try:
        return subprocess.run(args, capture_output=True, text=True, check=False).stdout
    except OSError:
        return ""


def machine_info() -> dict[str, Any]:
    """What the figures were measured on: cores (nproc), CPU model, memory, Python, commit."""
    model = ""
    for line in _command_output(["lscpu"]).splitlines():
        if line.startswith("Model name:"):
            model = line.split(":", 1)[1].strip()
            break
    mem_total = 0
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal:"):
                mem_total = int(line.split()[1]) * 1024
                break
    except OSError:
        pass
    commit = _command_output(["git", "-C", str(REPO_DIR), "rev-parse", "--short", "HEAD"]).strip()
    git = ["git", "-C", str(REPO_DIR)]
    planning = "backend/natprog/planning"
    dirty = _command_output([*git, "status", "--porcelain", "backend"])
    planner_dirty = _command_output([*git, "status", "--porcelain", planning])
    planner_commit = _command_output([*git, "log", "-1", "--format=%h", "--", planning]).strip()
    planner = hashlib.sha256()
    for path in sorted((REPO_DIR / "backend/natprog/planning").glob("*.py")):
        planner.update(path.read_bytes())
    return {
        "nproc": _command_output(["nproc"]).strip() or str(os.cpu_count()),
        "cpu_model": model or platform.processor() or "unknown",
        "memory_gib": round(mem_total / 2**30, 1),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "commit": commit,
        "backend_uncommitted_changes": bool(dirty.strip()),
        "planner_commit": planner_commit,
        "planner_uncommitted_changes": bool(planner_dirty.strip()),
        "planner_sources_sha256": planner.hexdigest()[:12],
        "date": datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "load_average": [round(x, 2) for x in os.getloadavg()],
    }


def script_command(script: str) -> str:
    """The exact command that runs a benchmark from the repository root."""
    return f".venv/bin/python bench/{script}"


# -- output -------------------------------------------------------------------------------
@contextmanager
def progress() -> Iterator[Progress]:
    """A rich progress bar (bar, count, elapsed, remaining) for runs longer than a few seconds."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    with Progress(
        TextColumn("[progress.description]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
    ) as bar:
        yield bar


def print_table(title: str, headers: Sequence[str], rows: Iterable[Row]) -> None:
    """Print a table to the terminal."""
    from rich.console import Console
    from rich.table import Table

    table = Table(title=title)
    for h in headers:
        table.add_column(h)
    for row in rows:
        table.add_row(*(str(c) for c in row))
    # Not a terminal (a log file, CI): wide enough for route templates, not rich's 80 columns.
    Console(width=None if sys.stdout.isatty() else 160).print(table)


def markdown_table(headers: Sequence[str], rows: Iterable[Row]) -> str:
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


@dataclass
class Target:
    """One figure checked against the issue's target (met None: no target, figure only)."""

    figure: str
    value: str
    target: str
    met: bool | None


class Report:
    """The results of one benchmark: tables printed now, and a section of RESULTS.md.

    `save()` writes `bench/results/<name>.md` (the section) and `<name>.json` (raw figures);
    `run_all.py` assembles RESULTS.md from the sections, so a single benchmark can be re-run
    without losing the others.
    """

    def __init__(self, name: str, title: str, why: str) -> None:
        self.name = name
        self.title = title
        self.parts: list[str] = [why.strip()]
        self.targets: list[Target] = []
        self.data: dict[str, Any] = {}
        self.started = datetime.now(UTC)

    def target(self, figure: str, value: str, target: str, ok: bool | None) -> None:
        self.targets.append(Target(figure, value, target, ok))

    def table(
        self, title: str, headers: Sequence[str], rows: Sequence[Row], *, echo: bool = True
    ) -> None:
        """A table in the section; printed too unless `echo` is False (long listings)."""
        if echo:
            print_table(title, headers, rows)
        self.parts.append(f"**{title}**\n\n{markdown_table(headers, rows)}")

    def note(self, text: str) -> None:
        print(text)
        self.parts.append(text.strip())

    def markdown(self, seconds: float) -> str:
        m = machine_info()
        head = [
            f"## {self.title}",
            "",
            f"Command: `{script_command(self.name + '.py')}` — measured "
            f"{self.started.strftime('%Y-%m-%d %H:%M UTC')}, ran {seconds:.0f} s; repository at "
            f"{m['commit']}, planner sources {m['planner_sources_sha256']}.",
            "",
        ]
        if self.targets:
            head += [
                markdown_table(
                    ("figure", "measured", "target", "met?"),
                    [(t.figure, t.value, t.target, met(t.met)) for t in self.targets],
                ),
                "",
            ]
        return "\n".join(head) + "\n" + "\n\n".join(self.parts) + "\n"

    def save(self, seconds: float) -> None:
        if self.targets:
            print_table(
                f"{self.title}: targets",
                ("figure", "measured", "target", "met?"),
                [(t.figure, t.value, t.target, met(t.met).strip("*")) for t in self.targets],
            )
        RESULTS_DIR.mkdir(exist_ok=True)
        (RESULTS_DIR / f"{self.name}.md").write_text(self.markdown(seconds))
        payload = {
            "name": self.name,
            "title": self.title,
            "started": self.started.isoformat(),
            "seconds": seconds,
            "machine": machine_info(),
            "targets": [asdict(t) for t in self.targets],
            "data": self.data,
        }
        (RESULTS_DIR / f"{self.name}.json").write_text(
            json.dumps(payload, indent=1, default=_json_default) + "\n"
        )
        print(f"wrote {RESULTS_DIR / self.name}.md and .json")


def _json_default(obj: object) -> object:
    if isinstance(obj, State):
        return obj.to_json()
    return str(obj)
