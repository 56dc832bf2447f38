"""The first run of the main job (run by hand: ``python benchmarks/bench_first_run.py``).

``vbi study`` of the built-in demo study from an empty folder, with an empty numba cache
(``NUMBA_CACHE_DIR`` a new temporary folder: every kernel is compiled, as after an
install), then again with that cache filled (a new empty output folder); ``--repeats``
pairs (default 3), reported as median and range. Wall time and
CPU time (this process's children: the ``vbi`` process, its workers and the compile
helper) of each, and the load average before the runs (the machine is shared: wall
times at a load above the core count are longer than on an idle machine, CPU times
are not). Replaces its section of ``benchmarks/RESULTS.md``.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _common import publish

START, END = "<!-- bench_first_run:start -->", "<!-- bench_first_run:end -->"
ROOT = Path(__file__).resolve().parents[1]


def _children_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def _study(cwd: Path, cache: Path) -> tuple[float, float]:
    """(wall, CPU) s of ``vbi study`` in ``cwd`` with numba's cache in ``cache``."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "PYTHONPATH": str(ROOT)}
    cpu0, t0 = _children_cpu(), time.perf_counter()
    subprocess.run([sys.executable, "-m", "vbi_backends.cli", "study"], cwd=cwd, env=env,
                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0, _children_cpu() - cpu0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3,
                    help="cold + warm pairs, each with a new empty numba cache (default 3)")
    args = ap.parse_args(argv)
    load = os.getloadavg()[0]
    cold, warm = [], []
    for _ in range(max(1, args.repeats)):
        with tempfile.TemporaryDirectory() as tmp:
            paths = [Path(tmp, n) for n in ("cache", "cold", "warm")]
            for p in paths:
                p.mkdir()
            cold.append(_study(paths[1], paths[0]))
            warm.append(_study(paths[2], paths[0]))
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    publish([
        START,
        "## First run of the main job (`bench_first_run.py`)",
        "",
        f"`vbi study` (the built-in demo, 96 crossings) from an empty folder on {cores} "
        f"cores, load average {load:.1f} before the runs; {len(cold)} repeats, each with a "
        "new empty numba cache: median (range).",
        "",
        "| numba cache | wall (s) | CPU (s) |",
        "|---|---:|---:|",
        f"| empty (first run after an install) | {_cell(cold, 0)} | {_cell(cold, 1)} |",
        f"| filled (every later run) | {_cell(warm, 0)} | {_cell(warm, 1)} |",
        END,
    ], START, END)
    return 0


def _cell(runs: list[tuple[float, float]], i: int) -> str:
    """Median (min-max) of column ``i`` of ``runs``, s."""
    v = sorted(r[i] for r in runs)
    return f"{statistics.median(v):.1f} ({v[0]:.1f}-{v[-1]:.1f})" if len(v) > 1 else f"{v[0]:.1f}"


if __name__ == "__main__":
    raise SystemExit(main())
