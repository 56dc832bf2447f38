"""A study's time histories as one labelled store (zarr or netCDF; extra ``io``).

:func:`histories_dataset` gathers the NPZ histories the store references (studies with
``[outputs] time_histories = true``) into one ``xarray.Dataset`` over the grid dimensions
present in the tasks (``sample, speed, description, backend, vehicle, lane, tyre``) and a
``step`` dimension (histories of different lengths, e.g. at different speeds, are padded
with NaN; ``n_steps`` holds each task's length); per-task arrays that are not histories
(``output_x``, ``moment_x``: not one value per time step) get a ``<name>_index`` dimension
instead of ``step``. A 2D history keeps its first column
(the first wheel or point), except the element forces of ``[outputs] elements``
(``element_force@<tag>``), which keep every component along a ``component_<k>``
dimension (``k`` components, e.g. 12 for a beam's ``localForce``). :func:`write_histories`
writes it, from the calling (parent) process only: workers never touch it, and its content
depends only on the store, so it is the same whatever the number of workers or the executor.
"""

from __future__ import annotations

import os
import sqlite3
from pathlib import Path
from typing import Any

import numpy as np

from ..labelled import GRID_DIMS, require
from .definition import Study

__all__ = ["histories_dataset", "write_histories"]


def histories_dataset(study: Study, folder: str | os.PathLike[str]) -> Any:
    """The histories of ``study`` stored in ``folder`` as an ``xarray.Dataset``.

    Raises
    ------
    ValueError
        No store in ``folder``, or no task with stored histories.
    """
    xr = require("study histories")
    folder = Path(folder)
    db = folder / "study.sqlite"
    if not db.is_file():
        raise ValueError(f"{folder}: no study store (study.sqlite); run the study first")
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        files = dict(con.execute("SELECT key, history FROM tasks WHERE history IS NOT NULL"))
    finally:
        con.close()
    tasks = [t for t in study.tasks() if t.key in files]
    if not tasks:
        raise ValueError(f"{folder}: no stored time histories (set [outputs] "
                         "time_histories = true)")
    dims = [d for d in GRID_DIMS if any(getattr(t, d, None) is not None for t in tasks)]
    coords = {d: list(dict.fromkeys(getattr(t, d) for t in tasks)) for d in dims}
    data: dict[str, list[tuple[tuple[int, ...], np.ndarray]]] = {}
    for t in tasks:
        at = tuple(coords[d].index(getattr(t, d)) for d in dims)
        with np.load(folder / files[t.key], allow_pickle=False) as z:
            nt = z["t"].shape[0] if "t" in z.files else None
            for name in z.files:
                a = np.asarray(z[name], dtype=float)
                key = name if nt is None or a.shape[:1] == (nt,) else (name,)
                data.setdefault(key, []).append((at, a))
    shape = tuple(len(coords[d]) for d in dims)
    out = {}
    steps = np.zeros(shape, dtype=np.int64)
    for name, items in data.items():
        n = max(a.shape[0] for _, a in items)
        if isinstance(name, tuple):                 # per-task data, e.g. output_x
            arr = np.full((*shape, n), np.nan)
            for at, a in items:
                arr[at][:a.shape[0]] = a.ravel()[:n]
            out[name[0]] = ((*dims, f"{name[0]}_index"), arr)
            continue
        if name.startswith("element_force@"):      # every component: (..., step, k)
            k = items[0][1].shape[1]
            arr = np.full((*shape, n, k), np.nan)
            for at, a in items:
                arr[at][:a.shape[0]] = a
            out[name] = ((*dims, "step", f"component_{k}"), arr)
            continue
        arr = np.full((*shape, n), np.nan)
        for at, a in items:
            arr[at][:a.shape[0]] = a.ravel()[:n] if a.ndim == 1 else a[:, 0]
            steps[at] = max(steps[at], a.shape[0])
        out[name] = ((*dims, "step"), arr)
    out["n_steps"] = (tuple(dims), steps)
    return xr.Dataset(out, coords={d: np.asarray(v) for d, v in coords.items()},
                      attrs={"study": study.name})


def write_histories(study: Study, folder: str | os.PathLike[str],
                    path: str | os.PathLike[str]) -> Path:
    """Write :func:`histories_dataset` to ``path`` (``.zarr``: a zarr store; ``.nc``:
    netCDF); returns the path. Open it with ``xr.open_zarr(path)``."""
    ds = histories_dataset(study, folder)
    p = Path(path)
    if p.suffix == ".zarr":
        ds.to_zarr(p, mode="w")
    elif p.suffix == ".nc":
        ds.to_netcdf(p)
    else:
        raise ValueError(f"path must end in .zarr or .nc; got {os.fspath(path)!r}")
    return p
