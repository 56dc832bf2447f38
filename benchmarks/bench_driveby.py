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
byte-identical for 1 and ``W`` workers on the first grid, and after a resume (the first
grid's store grown to twice the samples, against the fresh run). Every run is a fresh
interpreter. Beside the wall times it records the CPU time of each run's interpreter and
workers (:func:`resource.getrusage` of the reaped children), which the load of a shared
machine does not inflate: the per-crossing CPU figure divided by the cores is the wall
time of an idle machine.
Results go to its own section of ``benchmarks/RESULTS.md``.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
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


def _grid_run(samples: int, workers: int, folder: Path) -> int:
    """Run (or resume) the grid in ``folder`` and write its dataset; the crossings."""
    study, cfg = driveby_study(grid(samples))
    run_study(study, folder / "study", workers=workers, figures=False, force=True)
    table = long_table(read_metrics(folder / "study"), cfg.classes, cfg.labels,
                       float(build_bridge(study).eigen(1)[0][0]))
    write_dataset(folder, table)
    return len(table["sample"])


def _run(samples: int, workers: int, folder: Path) -> tuple[float, float, int]:
    """Wall time (s), CPU time (s) and crossings of one grid run in a fresh interpreter
    (as ``vbi driveby``: imports, pool start, workers' set-up included). The CPU time is
    that of the interpreter and its workers, all reaped when it exits."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, __file__, "--child", str(samples), str(workers),
                          str(folder)], check=True, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return wall, cpu, int(out.stdout.split()[-1])


def _same(a: Path, b: Path) -> bool:
    return all((a / f).read_bytes() == (b / f).read_bytes()
               for f in ("dataset.csv", "dataset.npz"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=1)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--child", nargs=3, metavar=("SAMPLES", "WORKERS", "FOLDER"),
                    help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(_grid_run(int(args.child[0]), int(args.child[1]), Path(args.child[2])))
        return
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        wall, cpu, n = _run(args.samples, args.workers, Path(tmp) / "wn")
        _run(args.samples, 1, Path(tmp) / "w1")
        same = _same(Path(tmp) / "w1", Path(tmp) / "wn")
        wall2, cpu2, _ = _run(2 * args.samples, args.workers, Path(tmp) / "w2")
        _run(2 * args.samples, args.workers, Path(tmp) / "wn")        # resumed: grown grid
        resumed = _same(Path(tmp) / "wn", Path(tmp) / "w2")
    load1 = os.getloadavg()
    step = max(wall2 - wall, 0.0)
    full = wall + step * (50 - args.samples) / args.samples
    cstep = max(cpu2 - cpu, 0.0)
    cfull = cpu + cstep * (50 - args.samples) / args.samples
    lines = [BEGIN, *machine_header("Drive-by benchmark grid (`bench_driveby.py`)", load0,
                                    load1),
             f"Grid: 4 damage states x 3 classes x 4 descriptions x 3 speeds x {args.samples} "
             f"samples = {n} crossings, H20-44 on `girder_bridge` (40 x 16), `modal`, "
             f"{args.workers} workers, each run a fresh `python` (imports, pool start and the "
             f"workers' set-up included): **{wall:.1f} s** wall; with {2 * args.samples} "
             f"samples {wall2:.1f} s, so {step / n * 1e3:.0f} ms per further crossing.", "",
             f"Extrapolated to the issue's 50 samples (7,200 crossings): **{full / 60:.1f} min** "
             f"on {args.workers} workers at this load (first run + the per-sample increment; "
             "target < 10 min).", "",
             f"CPU time (the run's interpreter and workers; the load of a shared machine does "
             f"not inflate it): {cpu:.1f} s for the first run, {cpu2:.1f} s with "
             f"{2 * args.samples} samples, so {cstep / n * 1e3:.0f} ms per further crossing; "
             f"7,200 crossings: {cfull / 60:.1f} CPU-min, i.e. **{cfull / 60 / args.workers:.1f}"
             f" min** on {args.workers} idle cores.", "",
             "| crossings | wall (s) | CPU (s) | workers | load (start, end) |",
             "|---|---|---|---|---|",
             f"| {n} | {wall:.1f} | {cpu:.1f} | {args.workers} | {load0[0]:.1f}, {load1[0]:.1f} |",
             f"| {2 * n} | {wall2:.1f} | {cpu2:.1f} | {args.workers} | {load0[0]:.1f}, "
             f"{load1[0]:.1f} |",
             f"| 7,200 (extrapolated) | {full:.0f} | {cfull:.0f} | {args.workers} | |", "",
             f"Dataset byte-identical for 1 and {args.workers} workers ({args.samples}-sample "
             f"grid): {'yes' if same else 'NO'}; after a resume (the {args.samples}-sample "
             f"store grown to {2 * args.samples} samples vs a fresh run): "
             f"{'yes' if resumed else 'NO'}.", END]
    publish(lines, BEGIN, END)


if __name__ == "__main__":
    main()
