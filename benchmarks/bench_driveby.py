"""Benchmark of the drive-by grid: 4 damage states x 3 roughness classes x 4 descriptions x
3 speeds x 50 samples = 7,200 crossings of an H20-44 on ``girder_bridge`` with ``modal``.

Run by hand::

    python benchmarks/bench_driveby.py [--samples N] [--workers W]

The machine is shared, so it runs the FULL grid with few samples: ``--samples`` (default
1) and twice that, each in a fresh pool, through ``vbi driveby``'s path (the study runner
with ``W`` local workers). The difference of the two wall times is the cost of
``--samples`` more samples without the per-run set-up (pool start, each worker's eigen-
solutions and modal reductions of the damaged bridges); the 50-sample figure is the
first run plus 49 / ``--samples`` such increments. It also checks that the dataset is
byte-identical for 1 and ``W`` workers on the first grid. Beside the wall times it
records the CPU time of every process (this one and its finished workers,
:func:`resource.getrusage`), which the load of a shared machine does not inflate: the
per-crossing CPU figure divided by the cores is the wall time of an idle machine.
Results go to its own section of ``benchmarks/RESULTS.md``.
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
from pathlib import Path

from _common import machine_header, publish

from vbi_backends.driveby.benchmark import driveby_study
from vbi_backends.driveby.dataset import long_table, write_dataset
from vbi_backends.study import read_metrics, run_study
from vbi_backends.study.simulation import build_bridge

BEGIN, END = "<!-- bench_driveby: begin -->", "<!-- bench_driveby: end -->"


def grid(samples: int) -> dict:
    """The issue's benchmark grid with ``samples`` samples."""
    return {
        "study": {"name": "bench-driveby", "seed": 20261222, "samples": samples},
        "grid": {"speeds": [8.0, 12.0, 16.0],
                 "descriptions": ["identical", "independent", "isotropic", "surface"],
                 "backends": ["modal"]},
        "road": {"class": "A", "dx": 0.05},
        "bridge": {"type": "girder_bridge", "damping": 0.02},
        "vehicle": {"type": "h20_44", "lane_offset": 1.8},
        "driveby": {
            "classes": ["A", "B", "C"], "band": [3.0, 7.0],
            "damage": [{"case": "healthy"},
                       {"case": "girder_segment", "alpha": 0.3, "index": 2, "x": [8.0, 17.0]},
                       {"case": "girder", "alpha": 0.2, "index": 0},
                       {"case": "modulus", "alpha": 0.1}],
            "sensor": {"noise_density": 1e-3, "sampling_rate": 200.0}},
    }


def _cpu() -> float:
    """CPU seconds (user + system) of this process and of its finished worker processes."""
    return sum(r.ru_utime + r.ru_stime for r in (resource.getrusage(resource.RUSAGE_SELF),
                                                  resource.getrusage(resource.RUSAGE_CHILDREN)))


def _run(samples: int, workers: int, folder: Path) -> tuple[float, float, int]:
    """Wall time (s), CPU time (s, every process) and crossings of one grid run."""
    study, cfg = driveby_study(grid(samples))
    t0, c0 = time.perf_counter(), _cpu()
    run_study(study, folder / "study", workers=workers, figures=False, force=True)
    table = long_table(read_metrics(folder / "study"), cfg.classes, cfg.labels,
                       float(build_bridge(study).eigen(1)[0][0]))
    write_dataset(folder, table)
    return time.perf_counter() - t0, _cpu() - c0, len(table["sample"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=1)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        wall, cpu, n = _run(args.samples, args.workers, Path(tmp) / "wn")
        _run(args.samples, 1, Path(tmp) / "w1")
        same = all((Path(tmp) / "w1" / f).read_bytes() == (Path(tmp) / "wn" / f).read_bytes()
                   for f in ("dataset.csv", "dataset.npz"))
        wall2, cpu2, _ = _run(2 * args.samples, args.workers, Path(tmp) / "w2")
    load1 = os.getloadavg()
    step = max(wall2 - wall, 0.0)
    full = wall + step * (50 - args.samples) / args.samples
    cstep = max(cpu2 - cpu, 0.0)
    cfull = cpu + cstep * (50 - args.samples) / args.samples
    lines = [BEGIN, *machine_header("Drive-by benchmark grid (`bench_driveby.py`)", load0,
                                    load1),
             f"Grid: 4 damage states x 3 classes x 4 descriptions x 3 speeds x {args.samples} "
             f"samples = {n} crossings, H20-44 on `girder_bridge` (40 x 16), `modal`, "
             f"{args.workers} workers: **{wall:.1f} s** wall; with {2 * args.samples} samples "
             f"{wall2:.1f} s, so {step / n * 1e3:.0f} ms per further crossing.", "",
             f"Extrapolated to the issue's 50 samples (7,200 crossings): **{full / 60:.1f} min** "
             f"on {args.workers} workers (first run + the per-sample increment; target "
             "< 10 min).", "",
             f"CPU time (every process; independent of the machine's load): {cpu:.1f} s for "
             f"the first run, {cstep / n * 1e3:.0f} ms per further crossing; for 7,200 "
             f"crossings {cfull / 60:.1f} CPU-min, i.e. **{cfull / 60 / args.workers:.1f} min** "
             f"on {args.workers} idle cores.", "",
             f"Dataset byte-identical for 1 and {args.workers} workers (1-sample grid): "
             f"{'yes' if same else 'NO'}.", END]
    publish(lines, BEGIN, END)


if __name__ == "__main__":
    main()
