"""Benchmark of a study's labelled histories store (``write_histories``; extra ``io``).

Run by hand::

    python benchmarks/bench_labelled.py        # about 2-3 minutes on 2 cores

Measures

1. the on-disk size of the zarr store (Blosc/zstd level 5, byte shuffle: the
   ``write_histories`` default) of a real study with ``[outputs] time_histories = true``
   (H20-44 on a 25 m beam, ``vertical``, class C) against the compressed NPZ files the
   runner writes for it (``histories/*.npz``, ``np.savez_compressed``), with zarr's own
   default codec and netCDF (uncompressed) beside it;
2. the memory of the parent: the ``tracemalloc`` peak of the process running
   ``run_study`` (local pool, 2 workers) over 1,000 and 4,000 synthetic tasks with and
   without time histories; (peak(4,000) - peak(1,000)) / 3,000 is the memory per task;
3. the ``tracemalloc`` peak of ``write_histories`` itself (it holds the padded
   histories of one slab of about 256 tasks) for the 1,000- and 4,000-task stores.

Results go to its own section of ``benchmarks/RESULTS.md`` (replaced on each run).
"""

from __future__ import annotations

import os
import shutil
import tempfile
import tracemalloc
from collections.abc import Callable
from pathlib import Path

from _common import machine_header, make_study, publish, study_base

from vbi_backends.study import Study, run_study
from vbi_backends.study.histories import histories_dataset, write_histories

RESULTS = Path(__file__).with_name("RESULTS.md")
BEGIN, END = "<!-- bench_labelled: begin -->", "<!-- bench_labelled: end -->"

BASE = study_base("bench-labelled", {"class": "C"}, {"type": "beam", "spans": [25.0]})
BASE["grid"]["backends"] = ["vertical"]
SYNTHETIC = {"function": "vbi_backends.study.tasks:synthetic_task", "histories": True}


def study(samples: int, histories: bool, task: dict | None = None) -> Study:
    """The benchmark study (``samples`` x 2 speeds x 2 descriptions, ``vertical``)."""
    base = {**BASE, "outputs": {"time_histories": histories}}
    return make_study(base, samples, task)


def size(path: Path) -> int:
    """Bytes of the files under ``path`` (or of the file ``path``)."""
    if path.is_file():
        return path.stat().st_size
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def peak(fn: Callable[[], object]) -> int:
    """``tracemalloc`` peak (bytes) of this process while it runs ``fn()``."""
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def sizes(tmp: Path) -> tuple[int, dict[str, int], int]:
    """NPZ bytes, store bytes by format, number of tasks, of the real study."""
    st = study(3, True)
    out = tmp / "real"
    run_study(st, out, workers=2, progress=False, figures=False)
    npz = size(out / "histories")
    stores = {"zarr (Blosc/zstd 5, shuffle)": size(write_histories(st, out, tmp / "h.zarr"))}
    histories_dataset(st, out).to_zarr(tmp / "default.zarr", mode="w")
    stores["zarr (zarr's default codec)"] = size(tmp / "default.zarr")
    stores["netCDF (uncompressed)"] = size(write_histories(st, out, tmp / "h.nc"))
    return npz, stores, st.n_tasks


def memory(tmp: Path) -> dict[str, tuple[int, int, int, int]]:
    """Per case: run peaks over 1,000 and 4,000 tasks, write peaks over the same."""
    out = {}
    for label, hist in (("time_histories = true", True), ("time_histories = false", False)):
        runs, writes = [], []
        for i, samples in enumerate((250, 1000)):
            st = study(samples, hist, SYNTHETIC)
            folder = tmp / f"m{hist}{i}"
            runs.append(peak(lambda st=st, f=folder: run_study(
                st, f, workers=2, progress=False, write_outputs=False)))
            if hist:
                writes.append(peak(lambda st=st, f=folder: write_histories(
                    st, f, f / "h.zarr")))
            shutil.rmtree(folder)
        out[label] = (*runs, *(writes or (0, 0)))
    return out


def main() -> None:
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        tmp_p = Path(tmp)
        npz, stores, n_real = sizes(tmp_p)
        run_study(study(5, True, SYNTHETIC), tmp_p / "warm", workers=2, progress=False,
                  write_outputs=False)            # one-time allocations: imports, caches
        mem = memory(tmp_p)
    load1 = os.getloadavg()
    text = [BEGIN, *machine_header("Labelled histories store (`benchmarks/bench_labelled.py`)",
                                   load0, load1),
            f"On-disk size, real study ({n_real} tasks: H20-44 on a 25 m beam, `vertical`, "
            "class C, 3 samples x 2 speeds x 2 descriptions, `[outputs] time_histories = "
            "true`):", "", "| store | bytes | / NPZ |", "|---|---|---|",
            f"| compressed NPZ files (`histories/*.npz`) | {npz:,} | 1.00 |"]
    text += [f"| {k} | {v:,} | {v / npz:.2f} |" for k, v in stores.items()]
    text += ["", "Target: zarr <= 1.2 x NPZ.", "",
             "Memory of the parent (`tracemalloc` peak of the process running `run_study`, "
             "local pool, 2 workers, synthetic task with a 2 x 50-step history):", "",
             "| outputs | peak, 1,000 tasks (MB) | peak, 4,000 tasks (MB) | per task (kB) | "
             "`write_histories` peak, 1,000 / 4,000 tasks (MB) |", "|---|---|---|---|---|"]
    for label, (r1, r4, w1, w4) in mem.items():
        wcol = f"{w1 / 1e6:.1f} / {w4 / 1e6:.1f}" if w1 else "-"
        text.append(f"| `{label}` | {r1 / 1e6:.1f} | {r4 / 1e6:.1f} | "
                    f"{(r4 - r1) / 3000 / 1e3:.2f} | {wcol} |")
    text += ["", "Per task = (peak(4,000) - peak(1,000)) / 3,000: the task list and the keys "
             "of the store, not the histories (each task's NPZ is written and dropped as it "
             "completes). `write_histories` runs after the study and appends slabs of "
             "whole samples of about 256 tasks (`SLAB_TASKS`): its peak grows with one "
             "slab's padded histories (tasks x steps x columns x 8 bytes) and the "
             "coordinates, not with the run.", END]
    publish(text, BEGIN, END, RESULTS)


if __name__ == "__main__":
    main()
