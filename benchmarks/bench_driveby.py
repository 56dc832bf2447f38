"""Benchmark of the drive-by grid: 4 damage states x 3 roughness classes x 4 descriptions x
3 speeds x 50 samples = 7,200 crossings of an H20-44 on ``girder_bridge`` with ``modal``.

Run by hand::

    python benchmarks/bench_driveby.py [--samples N] [--workers W]

The machine is shared, so it runs the FULL grid with few samples: ``--samples`` (default
1) and twice that, each in a fresh interpreter, through ``vbi driveby``'s path (the study
runner with ``W`` local workers), timing apart the tasks (the crossings in the pool) and
the outputs written after them in the main process (the study's ``metrics.csv``,
``summary.csv``, ``report.md`` and the drive-by dataset). It records wall and CPU time
(:func:`resource.getrusage` of the reaped interpreter and workers), which the load of a
shared machine does not inflate. The difference of the two runs' task CPU is the cost of
``--samples`` more samples without the per-run set-up (pool start, each worker's eigen-
solutions and modal reductions of the damaged bridges); the 50-sample figure of the tasks
is the first run plus 49 / ``--samples`` such increments, divided by the cores for an
idle machine. The outputs are reported as measured (not linear in the samples). It also
checks that the dataset is byte-identical for 1 and ``W`` workers on the first grid, and
after a resume (the first grid's store grown to twice the samples, against the fresh run).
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


def _cpu() -> float:
    """CPU seconds of this interpreter and of its reaped workers."""
    return sum(r.ru_utime + r.ru_stime for r in (resource.getrusage(resource.RUSAGE_SELF),
                                                  resource.getrusage(resource.RUSAGE_CHILDREN)))


def _grid_run(samples: int, workers: int, folder: Path) -> list[float]:
    """Run (or resume) the grid in ``folder`` as ``vbi driveby`` does and write its dataset.

    Returns the crossings, then wall and CPU seconds of the tasks (the pool's run), then
    of the study's generic outputs (``metrics.csv``, ``summary.csv``, ``report.md``:
    the same ``run_study`` call with nothing left to run) and the dataset.
    """
    study, cfg = driveby_study(grid(samples))
    t0, c0 = time.perf_counter(), _cpu()
    run_study(study, folder / "study", workers=workers, figures=False, force=True,
              write_outputs=False)
    t1, c1 = time.perf_counter(), _cpu()
    run_study(study, folder / "study", workers=workers, figures=False, force=True)
    table = long_table(read_metrics(folder / "study"), cfg.classes, cfg.labels,
                       float(build_bridge(study).eigen(1)[0][0]))
    write_dataset(folder, table)
    t2, c2 = time.perf_counter(), _cpu()
    return [len(table["sample"]), t1 - t0, c1 - c0, t2 - t1, c2 - c1]


def _run(samples: int, workers: int, folder: Path) -> dict[str, float]:
    """One grid run in a fresh interpreter (as ``vbi driveby``: imports, pool start,
    workers' set-up included): ``wall`` and ``cpu`` (s) of the whole run (the
    interpreter and its workers, all reaped when it exits), the crossings ``n`` and the
    phases of :func:`_grid_run` (``tasks_wall``, ``tasks_cpu``, ``out_wall``, ``out_cpu``)."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, __file__, "--child", str(samples), str(workers),
                          str(folder)], check=True, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    n, tw, tc, ow, oc = (float(v) for v in out.stdout.split()[-5:])
    return {"wall": wall, "cpu": cpu, "n": int(n), "tasks_wall": tw, "tasks_cpu": tc,
            "out_wall": ow, "out_cpu": oc}


def _same(a: Path, b: Path) -> bool:
    return all((a / f).read_bytes() == (b / f).read_bytes()
               for f in ("dataset.csv", "dataset.npz"))


def _report(r1: dict[str, float], r2: dict[str, float], samples: int, workers: int,
            load0: tuple[float, ...], load1: tuple[float, ...]) -> list[str]:
    """The Markdown lines of the figures: a table of both runs and the per-crossing CPU
    cost of the tasks (the increment between the runs), extrapolated to 7,200 crossings
    (the first run's tasks plus 49 / ``samples`` increments). The outputs are not
    extrapolated: their cost is not linear in the samples (one sample gives no
    intervals)."""
    n, k = r1["n"], (50 - samples) / samples
    inc = max(r2["tasks_cpu"] - r1["tasks_cpu"], 0.0)
    tasks_full = r1["tasks_cpu"] + inc * k
    rows = [f"| {r['n']} | {r['wall']:.1f} | {r['cpu']:.1f} | {r['tasks_wall']:.1f} | "
            f"{r['tasks_cpu']:.1f} | {r['out_wall']:.1f} | {r['out_cpu']:.1f} | {workers} |"
            for r in (r1, r2)]
    return [
        f"Grid: 4 damage states x 3 classes x 4 descriptions x 3 speeds x {samples} and "
        f"{2 * samples} samples ({n} and {r2['n']} crossings), H20-44 on `girder_bridge` "
        f"(40 x 16), `modal`, {workers} workers, each run a fresh `python` as `vbi driveby` "
        "(imports, pool start, the workers' set-up included); load average "
        f"{load0[0]:.1f} at start, {load1[0]:.1f} at end. Seconds; CPU = the run's "
        "interpreter and workers (not inflated by the load of a shared machine); 'tasks' = "
        "the crossings in the pool, 'outputs' = the study's generic `metrics.csv`, "
        "`summary.csv`, `report.md` plus the drive-by dataset, in the main process.", "",
        "| crossings | wall | CPU | tasks wall | tasks CPU | outputs wall | outputs CPU "
        "| workers |", "|---|---|---|---|---|---|---|---|", *rows, "",
        f"Tasks: {inc / n * 1e3:.0f} ms CPU per further crossing; 7,200 crossings "
        f"{tasks_full / 60:.1f} CPU-min (set-up included), i.e. "
        f"**{tasks_full / 60 / workers:.1f} min** on {workers} idle cores. Outputs (one "
        f"core): {r1['out_cpu']:.0f} s CPU with {samples} sample(s), {r2['out_cpu']:.0f} s "
        f"with {2 * samples}; not extrapolated (not linear in the samples).", ""]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=1)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--child", nargs=3, metavar=("SAMPLES", "WORKERS", "FOLDER"),
                    help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(*_grid_run(int(args.child[0]), int(args.child[1]), Path(args.child[2])))
        return
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        r1 = _run(args.samples, args.workers, Path(tmp) / "wn")
        _run(args.samples, 1, Path(tmp) / "w1")
        same = _same(Path(tmp) / "w1", Path(tmp) / "wn")
        r2 = _run(2 * args.samples, args.workers, Path(tmp) / "w2")
        _run(2 * args.samples, args.workers, Path(tmp) / "wn")        # resumed: grown grid
        resumed = _same(Path(tmp) / "wn", Path(tmp) / "w2")
    load1 = os.getloadavg()
    lines = [BEGIN, *machine_header("Drive-by benchmark grid (`bench_driveby.py`)", load0,
                                    load1), *_report(r1, r2, args.samples, args.workers,
                                                     load0, load1),
             f"Dataset byte-identical for 1 and {args.workers} workers ({args.samples}-sample "
             f"grid): {'yes' if same else 'NO'}; after a resume (the {args.samples}-sample "
             f"store grown to {2 * args.samples} samples vs a fresh run): "
             f"{'yes' if resumed else 'NO'}.", END]
    publish(lines, BEGIN, END)


if __name__ == "__main__":
    main()
