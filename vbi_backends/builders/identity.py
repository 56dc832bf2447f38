"""Identity of what a study builds: digests of tables, vehicles, functions and files.

A study's fingerprint and the per-process model caches are keyed by these:
:func:`table_digest` (a table's keys and the bytes of its files),
:func:`vehicle_digest` (a vehicle's resolved parameters), :func:`callable_identity`
(a task function's name and source) and :func:`input_files` (every file a
definition's models read).
"""

from __future__ import annotations

import dataclasses
import hashlib
import inspect
import json
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from .paths import file_digest, resolve_path
from .roads import is_fit_file
from .tables import BRIDGE_PATH_KEYS, vehicle_file

__all__ = ["callable_identity", "input_files", "table_digest", "vehicle_digest"]


def _jsonable(value: Any) -> Any:
    """``value`` as JSON-ready data: dataclasses as dicts, floats as exact ``repr`` text."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, float):
        return repr(value)           # exact, and inf/nan are text
    return value


def vehicle_digest(vehicle: Any) -> str:
    """SHA-256 of a vehicle's resolved parameters (its :class:`VehicleSpec`, exact floats).

    Parameters
    ----------
    vehicle : vbi_backends.vehicles.Vehicle
        Any built vehicle (its ``spec``: masses, stiffnesses, geometry).

    Returns
    -------
    str
        64 hex digits; equal for two vehicles with bit-equal parameters, however
        they were written (library name, TOML file or factory keywords).
    """
    text = json.dumps(_jsonable(vehicle.spec), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def callable_identity(fn: Callable[..., Any]) -> dict[str, str]:
    """The identity of a task function: its import name and a digest of its source.

    Parameters
    ----------
    fn : callable
        The function.

    Returns
    -------
    dict
        ``{"name": "module:qualname", "source": sha256 of its source text}``;
        ``source`` is ``""`` when the source cannot be read (a built-in, a lambda
        typed at the prompt).
    """
    name = f"{getattr(fn, '__module__', '?')}:{getattr(fn, '__qualname__', repr(fn))}"
    try:
        src = inspect.getsource(fn)
    except (OSError, TypeError):
        src = ""
    return {"name": name, "source": hashlib.sha256(src.encode()).hexdigest() if src else ""}


def table_digest(table: Mapping[str, Any], base_dir: str | os.PathLike[str] | None) -> str:
    """A cache key of one bridge or vehicle table: its keys and the bytes of its files.

    Two equal keys build the same model (a file edited between two builds in one
    process changes the key, so per-process caches never serve a stale model).
    """
    files = [*input_files(table, (), (), base_dir).values(),
             *input_files({}, (table,), (), base_dir).values()]
    doc = {"table": dict(table), "files": [file_digest(p, str(p)) for p in files]}
    return json.dumps(doc, sort_keys=True, default=repr)


def input_files(bridge: Mapping[str, Any], vehicles: Sequence[Mapping[str, Any]],
                descriptions: Sequence[Any], base_dir: str | os.PathLike[str] | None,
                road: Mapping[str, Any] | None = None) -> dict[str, Path]:
    """Every file the models of a definition read, ``{label: resolved path}``.

    The bridge's matrix files, the vehicles' TOML files, the coherence fit
    files among the road descriptions and the measured road file of the
    ``road`` table (``measured``, label ``"road.measured"``).
    """
    out: dict[str, Path] = {}
    if road is not None and "measured" in road:
        out["road.measured"] = resolve_path(road["measured"], base_dir, "[road] measured")
    kind = bridge.get("type")
    for k in BRIDGE_PATH_KEYS.get(str(kind), ()):
        if isinstance(bridge.get(k), str):
            out[f"bridge.{k}"] = resolve_path(bridge[k], base_dir, f"[bridge] {k}")
    for i, tab in enumerate(vehicles):
        p = vehicle_file(tab, base_dir, f"vehicles[{i}]")
        if p is not None:
            out[f"vehicles[{i}]"] = p
    for d in descriptions:
        if is_fit_file(d):
            out[f"description {d}"] = resolve_path(d, base_dir, "description")
    return out
