"""Labelled results: a :class:`~vbi_backends.Result` as an ``xarray.Dataset``, study metrics
as a labelled table (extra ``io``: ``pip install 'roadsurf-vbi[io]'``).

Dimensions of a result dataset (:func:`result_dataset`):

========================  =========================================================
``time``                  time points (``t``, s)
``wheel``                 simulated wheels of all passes
``tyre``                  physical tyres (when a wheel stands for several)
``point``                 recorded deck points (``output_x``, ``output_y``, m)
``section``               recorded moment sections (``moment_x``, m)
``vehicle_dof``           vehicle DOFs (``"<pass>:<dof>"`` names)
``vehicle``               vehicle passes (``comfort_dofs``)
``bridge_dof``            bridge DOFs (``dof_history``, when kept)
========================  =========================================================

Every variable carries its SI unit in ``attrs["units"]``; the run's metadata is the JSON
attribute ``metadata``. Boolean arrays are stored as ``int8`` with ``attrs["dtype"] =
"bool"`` (netCDF has no boolean type) and restored on reading, so a Result written to
netCDF and read back has bit-identical float64 arrays (:func:`result_fields`).

This module imports no other part of the package (it is a leaf): :class:`Result` calls it.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

__all__ = ["GRID_DIMS", "field_labels", "metrics_table", "require", "result_dataset",
           "result_fields"]

#: Study grid columns used as dimensions of a labelled metrics table, in this order.
GRID_DIMS: tuple[str, ...] = ("sample", "speed", "description", "backend", "vehicle",
                              "lane", "tyre")

# variable -> (dimensions, units)
_VARS: dict[str, tuple[tuple[str, ...], str]] = {
    "wheel_x": (("time", "wheel"), "m"),
    "on_deck": (("time", "wheel"), "1"),
    "contact_force": (("time", "wheel"), "N"),
    "in_contact": (("time", "wheel"), "1"),
    "static_wheel_load": (("wheel",), "N"),
    "wheel_y": (("wheel",), "m"),
    "wheel_pass": (("wheel",), "1"),
    "vehicle_displacement": (("time", "vehicle_dof"), "m or rad"),
    "vehicle_acceleration": (("time", "vehicle_dof"), "m/s^2 or rad/s^2"),
    "comfort_dofs": (("vehicle",), "1"),
    "output_x": (("point",), "m"),
    "output_y": (("point",), "m"),
    "displacement": (("time", "point"), "m"),
    "static_displacement": (("time", "point"), "m"),
    "moment_x": (("section",), "m"),
    "moment": (("time", "section"), "N m"),
    "static_moment": (("time", "section"), "N m"),
    "dof_history": (("time", "bridge_dof"), "m or rad (modal: modal coordinates)"),
    "tyre_wheel": (("tyre",), "1"),
    "tyre_share": (("tyre",), "1"),
}


def field_labels(name: str) -> tuple[tuple[str, ...], str] | None:
    """The dimensions and SI units of the Result field ``name``
    (e.g. ``(("time", "wheel"), "N")`` for ``contact_force``), or None for other names."""
    return _VARS.get(name)


def require(what: str = "labelled results") -> Any:
    """The ``xarray`` module, or ValueError saying how to install the extra."""
    try:
        import xarray as xr
    except ImportError:
        raise ValueError(f"{what} need xarray: pip install 'roadsurf-vbi[io]' (xarray, "
                         "netCDF4, zarr, pandas)") from None
    return xr


def result_dataset(result: Any, metadata: str) -> Any:
    """The fields of a Result as an ``xarray.Dataset`` (module docstring); ``metadata`` is
    the run's metadata as JSON text."""
    xr = require()
    data = {}
    for name, (dims, units) in _VARS.items():
        v = getattr(result, name, None)
        if v is None:
            continue
        a = np.asarray(v)
        attrs = {"units": units}
        if a.dtype == bool:
            a, attrs["dtype"] = a.astype(np.int8), "bool"
        data[name] = xr.Variable(dims, a, attrs=attrs)
    coords = {"time": xr.Variable(("time",), np.asarray(result.t), {"units": "s"}),
              "vehicle_dof": xr.Variable(("vehicle_dof",),
                                         np.array(result.vehicle_dofs, dtype=str))}
    return xr.Dataset(data, coords=coords, attrs={"metadata": metadata,
                                                  "conventions": "roadsurf-vbi Result"})


def result_fields(ds: Any) -> dict[str, Any]:
    """Constructor keywords of a Result from a dataset written by :func:`result_dataset`
    (``Result(**result_fields(ds))``)."""
    if "time" not in ds.coords or "metadata" not in ds.attrs:
        raise ValueError("not a Result dataset (no 'time' coordinate or 'metadata' "
                         "attribute); write it with Result.to_xarray()")
    kw: dict[str, Any] = {"t": np.asarray(ds["time"].values)}
    for name in _VARS:
        if name in ds.variables:
            a = np.asarray(ds[name].values)
            if ds[name].attrs.get("dtype") == "bool":
                a = a.astype(bool)
            kw[name] = a
    kw["vehicle_dofs"] = tuple(str(s) for s in ds["vehicle_dof"].values)
    kw["metadata"] = json.loads(str(ds.attrs["metadata"]))
    return kw


def metrics_table(columns: dict[str, np.ndarray], as_: str) -> Any:
    """Study metrics (:func:`~vbi_backends.study.read_metrics` columns) as a
    ``pandas.DataFrame`` (``as_="pandas"``, one row per task) or an ``xarray.Dataset``
    (``as_="xarray"``) with the grid columns present among :data:`GRID_DIMS` as dimensions
    (``ds.sel(description="isotropic", speed=25.0)``); cells no task ran are NaN."""
    if as_ not in ("pandas", "xarray"):
        raise ValueError(f"as_ must be 'dict', 'pandas' or 'xarray'; got {as_!r}")
    try:
        import pandas as pd
    except ImportError:
        raise ValueError("read_metrics(as_=...) needs pandas: pip install "
                         "'roadsurf-vbi[io]'") from None
    df = pd.DataFrame(columns)
    if as_ == "pandas":
        return df
    require("read_metrics(as_='xarray')")
    dims = [d for d in GRID_DIMS if d in df.columns]
    if df.duplicated(subset=dims).any():
        raise ValueError(f"metrics rows are not unique over the grid columns {dims}")
    return df.set_index(dims).to_xarray()

