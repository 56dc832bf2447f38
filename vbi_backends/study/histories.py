"""A study's time histories as one labelled store (zarr or netCDF; extra ``io``).

:func:`histories_dataset` gathers the NPZ histories the store references (studies with
``[outputs] time_histories = true``) into one ``xarray.Dataset`` over the grid dimensions
present in the tasks (``sample, speed, description, backend, vehicle, lane, tyre``) and a
``step`` dimension (histories of different lengths, e.g. at different speeds, are padded
with NaN; ``n_steps`` holds each task's length). A 2D history keeps every column along the
Result's second dimension (``wheel``, ``point``, ``vehicle_dof``, ``section``; see
:func:`vbi_backends.labelled.field_labels`), the element forces of ``[outputs] elements``
(``element_force@<tag>``) along ``component_<k>`` (``k`` components, e.g. 12 for a beam's
``localForce``); per-task arrays that are not histories (``output_x``, ``moment_x``: not
one value per time step) get a ``<name>_index`` dimension. Values are float64 with the
Result's SI units in ``attrs["units"]``. :func:`write_histories`
writes it, from the calling (parent) process only: workers never touch it, and its content
depends only on the store, so it is the same whatever the number of workers or the executor.
"""

from __future__ import annotations

import os
import sqlite3
from pathlib import Path
from typing import Any

import numpy as np

from ..labelled import GRID_DIMS, field_labels, require
from .definition import Study

__all__ = ["SLAB_TASKS", "ZARR_COMPRESSOR", "histories_dataset", "write_histories",
           "zarr_encoding"]


def histories_dataset(study: Study, folder: str | os.PathLike[str]) -> Any:
    """The histories of ``study`` stored in ``folder`` as an ``xarray.Dataset``.

    Raises
    ------
    ValueError
        No store in ``folder``, or no task with stored histories.
    """
    grid = _Grid(study, Path(folder))
    return grid.dataset(grid.tasks)


class _Grid:
    """The tasks of ``study`` with stored histories, their grid coordinates and the
    layout of every variable (read once through all NPZ files: no array is kept)."""

    def __init__(self, study: Study, folder: Path) -> None:
        self.study, self.folder = study, folder
        self.files = _history_files(folder)
        self.tasks = [t for t in study.tasks() if t.key in self.files]
        if not self.tasks:
            raise ValueError(f"{folder}: no stored time histories (set [outputs] "
                             "time_histories = true)")
        self.dims = [d for d in GRID_DIMS
                     if any(getattr(t, d, None) is not None for t in self.tasks)]
        self.coords = {d: list(dict.fromkeys(getattr(t, d) for t in self.tasks))
                       for d in self.dims}
        sizes: dict[str, list[int]] = {}
        tails: dict[str, tuple[str, ...]] = {}
        for t in self.tasks:
            for name, a, tail in self._arrays(t):
                tails.setdefault(name, tail)
                old = sizes.setdefault(name, list(a.shape))
                sizes[name] = [max(m, n) for m, n in zip(old, a.shape)]
        self.layout = _separate_conflicting_columns(
            {name: (tails[name], tuple(sizes[name])) for name in tails})

    def _arrays(self, task: Any) -> list[tuple[str, np.ndarray, tuple[str, ...]]]:
        """``(name, array, dimensions after the grid ones)`` of one task's NPZ file."""
        with np.load(self.folder / self.files[task.key], allow_pickle=False) as z:
            nt = z["t"].shape[0] if "t" in z.files else None
            return [(name, *_layout(name, np.asarray(z[name], dtype=float), nt))
                    for name in z.files]

    def dataset(self, tasks: list[Any]) -> Any:
        """The dataset of ``tasks`` (all of them, or those of some samples): grid
        coordinates of ``tasks`` along ``sample``, of all the tasks along the others."""
        xr = require("study histories")
        coords = {**self.coords, "sample": list(dict.fromkeys(t.sample for t in tasks))}
        shape = tuple(len(coords[d]) for d in self.dims)
        out = {name: np.full((*shape, *n), np.nan) for name, (_, n) in self.layout.items()}
        steps = np.zeros(shape, dtype=np.int64)
        for t in tasks:
            at = tuple(coords[d].index(getattr(t, d)) for d in self.dims)
            for name, a, tail in self._arrays(t):
                out[name][at][tuple(slice(0, n) for n in a.shape)] = a
                if tail[0] == "step":
                    steps[at] = max(steps[at], a.shape[0])
        variables = {name: xr.Variable((*self.dims, *self.layout[name][0]), arr,
                                       _units(name)) for name, arr in out.items()}
        variables["n_steps"] = xr.Variable(tuple(self.dims), steps, {"units": "1"})
        return xr.Dataset(variables, attrs={"study": self.study.name},
                          coords={d: np.asarray(coords[d]) for d in self.dims})


def _units(name: str) -> dict[str, str]:
    """``{"units": ...}`` of a history variable (the Result's SI units; ``t``: s), or {}."""
    labels = field_labels(name)
    units = "s" if name == "t" else labels[1] if labels else None
    return {"units": units} if units else {}


_Layout = dict[str, tuple[tuple[str, ...], tuple[int, ...]]]


def _separate_conflicting_columns(layout: _Layout) -> _Layout:
    """``layout`` (name -> (dimensions, sizes) after the grid ones) with the column
    dimension of a variable renamed to ``<name>_column`` when an earlier variable has that
    dimension with another length (e.g. ``point`` of histories at other points)."""
    seen: dict[str, int] = {}
    out = {}
    for name, (dims, sizes) in layout.items():
        dim, n = dims[-1], sizes[-1]
        if (dims[-2:-1] == ("step",) and not dim.startswith(("component_", f"{name}_"))
                and seen.setdefault(dim, n) != n):
            dims = (*dims[:-1], f"{name}_column")
        out[name] = (dims, sizes)
    return out


def _history_files(folder: Path) -> dict[str, str]:
    """``{task key: NPZ file relative to folder}`` of the tasks with stored histories."""
    db = folder / "study.sqlite"
    if not db.is_file():
        raise ValueError(f"{folder}: no study store (study.sqlite); run the study first")
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        return dict(con.execute("SELECT key, history FROM tasks WHERE history IS NOT NULL"))
    finally:
        con.close()


def _layout(name: str, a: np.ndarray, nt: int | None) -> tuple[np.ndarray, tuple[str, ...]]:
    """The array ``a`` of one task and the names of its dimensions after the grid ones:
    ``("<name>_index",)`` for per-task data (first axis not ``nt`` long), ``("step",)``
    for a 1D history, ``("step", <column>)`` for a 2D one (columns: ``component_<k>`` of
    element forces, the Result's second dimension, e.g. ``wheel`` or ``point``, or
    ``<name>_column``; trailing axes are flattened into it)."""
    if nt is None or a.shape[:1] != (nt,):
        return a.ravel(), (f"{name}_index",)
    if a.ndim == 1:
        return a, ("step",)
    a = a.reshape(nt, -1)
    if name.startswith("element_force@"):
        return a, ("step", f"component_{a.shape[1]}")
    labels = field_labels(name)
    col = labels[0][-1] if labels and len(labels[0]) == 2 else f"{name}_column"
    return a, ("step", col if col not in GRID_DIMS else f"{name}_column")


def write_histories(study: Study, folder: str | os.PathLike[str],
                    path: str | os.PathLike[str]) -> Path:
    """Write :func:`histories_dataset` to ``path`` (``.zarr``: a zarr store; ``.nc``:
    netCDF) and return the path; an existing store at ``path`` is replaced. Open it with
    ``xr.open_zarr(path)`` (or ``xr.open_dataset``).

    A zarr store is written in slabs of whole samples of about :data:`SLAB_TASKS` tasks
    (at least one sample), appended along ``sample``, so only one slab's histories are in
    memory at once; netCDF is written whole. Zarr variables are compressed with
    Blosc/zstd level 5 and byte shuffle (:data:`ZARR_COMPRESSOR`); string coordinates
    are stored as variable-length strings.
    """
    p = Path(path)
    if p.suffix not in (".zarr", ".nc"):
        raise ValueError(f"path must end in .zarr or .nc; got {os.fspath(path)!r}")
    grid = _Grid(study, Path(folder))
    if p.suffix == ".nc":
        grid.dataset(grid.tasks).to_netcdf(p)
        return p
    samples = grid.coords["sample"]
    per = max(1, SLAB_TASKS * len(samples) // len(grid.tasks))     # samples per slab
    for i in range(0, len(samples), per):
        slab = set(samples[i:i + per])
        ds = grid.dataset([t for t in grid.tasks if t.sample in slab])
        for name in ds.coords:
            if ds[name].dtype.kind == "U":
                ds[name] = ds[name].astype(object)
        if i == 0:
            ds.to_zarr(p, mode="w", encoding={v: zarr_encoding() for v in ds.data_vars})
        else:
            ds.to_zarr(p, append_dim="sample")
    return p


#: Tasks per slab appended to a zarr store by :func:`write_histories` (whole samples).
SLAB_TASKS = 256

#: Blosc settings of the zarr store: zstd, level 5, byte shuffle (see docs/imports.md).
ZARR_COMPRESSOR: dict[str, Any] = {"cname": "zstd", "clevel": 5, "shuffle": "shuffle"}


def zarr_encoding() -> dict[str, Any]:
    """The ``encoding`` of one variable for ``Dataset.to_zarr`` with
    :data:`ZARR_COMPRESSOR`, for the installed zarr (2: ``compressor``; 3: ``compressors``)."""
    import zarr

    if int(zarr.__version__.split(".")[0]) >= 3:
        return {"compressors": [zarr.codecs.BloscCodec(**ZARR_COMPRESSOR)]}
    from numcodecs import Blosc

    return {"compressor": Blosc(cname="zstd", clevel=5, shuffle=Blosc.SHUFFLE)}
