"""The first run of the main job (run by hand: ``python benchmarks/bench_first_run.py``).

``vbi study`` of the built-in demo study from an empty folder, with an empty numba cache
(``NUMBA_CACHE_DIR`` a new temporary folder: every kernel is compiled, as after an
install), then again with that cache filled (a new empty output folder). Wall time and
CPU time (this process's children: the ``vbi`` process, its workers and the compile
helper) of each, and the load average before the runs (the machine is shared: wall
times at a load above the core count are longer than on an idle machine, CPU times
are not). Replaces its section of ``benchmarks/RESULTS.md``.
"""

from __future__ import annotations

import os
import resource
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


def main() -> int:
    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        cache, cold, warm = Path(tmp, "cache"), Path(tmp, "cold"), Path(tmp, "warm")
        for p in (cache, cold, warm):
            p.mkdir()
        cold_wall, cold_cpu = _study(cold, cache)
        warm_wall, warm_cpu = _study(warm, cache)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    publish([
        START,
        "## First run of the main job (`bench_first_run.py`)",
        "",
        f"`vbi study` (the built-in demo, 96 crossings) from an empty folder on {cores} "
        f"cores, load average {load:.1f} before the runs.",
        "",
        "| numba cache | wall (s) | CPU (s) |",
        "|---|---:|---:|",
        f"| empty (first run after an install) | {cold_wall:.1f} | {cold_cpu:.1f} |",
        f"| filled (every later run) | {warm_wall:.1f} | {warm_cpu:.1f} |",
        END,
    ], START, END)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
