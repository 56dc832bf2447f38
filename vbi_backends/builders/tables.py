"""TOML / dict tables -> models: bridges, vehicles, road features, speed profiles.

* bridges: ``type`` = a key of :data:`BRIDGE_TYPES` plus that factory's
  keyword arguments (:func:`build_bridge`);
* vehicles: ``type`` = a key of :data:`VEHICLE_TYPES` plus its keyword
  arguments, or ``file = "truck.toml"`` (a vehicle TOML file,
  :func:`vbi_backends.vehicles.load`) (:func:`build_vehicle`);
* road features (``[[bumps]]``): :data:`ROAD_FEATURE_TYPES` (:func:`build_bump`);
* speed profiles (``speed_profile``): :func:`build_speed_profile`; speeds:
  :func:`check_speed`;
* metrics of a study task: :data:`METRICS`.

Every table key is checked against the factory's signature:
an unknown key or text where a number is expected is refused, naming the key.
"""

from __future__ import annotations

import inspect
import math
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .. import bridges, vehicles
from ..features import Bump, JointGap, JointStep, SettlementDip
from ..motion import SpeedProfile
from .paths import resolve_path

__all__ = [
    "BRIDGE_PATH_KEYS",
    "BRIDGE_TYPES",
    "METRICS",
    "MIN_SPEED",
    "ROAD_FEATURE_TYPES",
    "VEHICLE_TYPES",
    "build_bridge",
    "build_bump",
    "build_speed_profile",
    "build_vehicle",
    "check_speed",
    "vehicle_file",
]

#: Metrics a study task can report: name -> (unit, depends on an output point, meaning).
#: Extent rule: every metric is measured while the vehicle is on the deck (per tyre or
#: wheel: the samples where that tyre / wheel is on the deck; body metrics: while any
#: wheel of the first vehicle is); the DAFs are ratios of deck responses, which exist
#: only while the deck is loaded. No metric includes the rigid approach.
METRICS: dict[str, tuple[str, bool, str]] = {
    "daf_deflection": ("-", True, "dynamic amplification of the deflection (max dynamic / "
                                  "max quasi-static)"),
    "daf_moment": ("-", True, "dynamic amplification of the bending moment"),
    "max_contact_force": ("N", False, "largest TYRE contact force while that tyre is on the "
                          "deck (per tyre on every backend: Result.max_tyre_force)"),
    "dlc": ("-", False, "dynamic load coefficient: std / mean of the wheel forces on the "
                        "bridge, largest over the wheels"),
    "liftoff_count": ("-", False, "number of tyre lift-off events on the deck "
                                  "(Result.tyre_liftoff(window='deck'))"),
    "body_acc_rms": ("m/s^2", False, "RMS vertical acceleration of the vehicle body on the "
                                     "deck"),
    "body_acc_rms_wk": ("m/s^2", False, "RMS of the ISO 2631 Wk-weighted body acceleration "
                                        "on the deck"),
    "body_roll_acc_rms": ("rad/s^2", False, "RMS roll acceleration of the vehicle body on "
                          "the deck (NaN for a model without roll: planar, vertical)"),
    "body_pitch_acc_rms": ("rad/s^2", False, "RMS pitch acceleration of the vehicle body on "
                           "the deck (NaN for a model without pitch: vertical)"),
}

#: Bridge factories by file ``type`` (functions of :mod:`vbi_backends.bridges`).
BRIDGE_TYPES: tuple[str, ...] = ("beam", "continuous_slab", "from_matrices", "girder_bridge",
                                 "girder_deck", "opensees", "ospgrillage", "slab")
#: File types whose factory has another name in :mod:`vbi_backends.bridges`.
_BRIDGE_FACTORIES: dict[str, str] = {"opensees": "from_opensees_script",
                                     "ospgrillage": "from_ospgrillage"}
#: Bridge keys that are file paths (resolved against the file that names them).
BRIDGE_PATH_KEYS: dict[str, tuple[str, ...]] = {"from_matrices": ("M", "K", "C"),
                                                "opensees": ("script",),
                                                "ospgrillage": ("file",)}

#: Vehicle factories by file ``type`` (functions of :mod:`vbi_backends.vehicles`).
VEHICLE_TYPES: tuple[str, ...] = ("h20_44", "half_car", "hs20_44", "load", "moving_force",
                                  "quarter_car", "sprung_mass")

#: Slowest vehicle speed a scenario or study file accepts, m/s (0.36 km/h: slower
#: crossings are quasi-static; use ``Bridge.static`` influence lines instead).
MIN_SPEED = 0.1


def check_speed(where: str, value: Any) -> float:
    """``value`` as a vehicle speed in m/s, ``>= MIN_SPEED`` and finite.

    Raises
    ------
    ValueError
        Not a number, not finite, or below :data:`MIN_SPEED` (naming ``where``).
    """
    if isinstance(value, (bool, str)) or not isinstance(value, (int, float, np.number)):
        raise ValueError(f"{where} must be a speed in m/s (>= {MIN_SPEED:g}); got {value!r}")
    v = float(value)
    if not (np.isfinite(v) and v >= MIN_SPEED):
        raise ValueError(f"{where} must be a finite speed >= {MIN_SPEED:g} m/s (slower "
                         f"crossings are quasi-static); got {value!r}")
    return v


def _numeric_annotation(param: inspect.Parameter) -> bool:
    ann = param.annotation
    text = ann if isinstance(ann, str) else getattr(ann, "__name__", str(ann))
    return ("float" in text or "int" in text) and "str" not in text and "Any" not in text


def _call_factory(fn: Callable[..., Any], kwargs: dict[str, Any], where: str) -> Any:
    """Call a factory with file keys, refusing text where the factory wants a number."""
    sig = inspect.signature(fn)
    for k, v in kwargs.items():
        param = sig.parameters.get(k)
        if param is None:
            allowed = ", ".join(repr(p) for p in sig.parameters)
            raise ValueError(f"{where}: unknown key {k!r}; allowed: {allowed}")
        if _numeric_annotation(param) and (isinstance(v, str) or (
                isinstance(v, list) and any(isinstance(e, str) for e in v))):
            raise ValueError(f"{where} {k} must be a number (or a list of numbers), not "
                             f"text; got {v!r}")
    try:
        return fn(**kwargs)
    except TypeError as exc:
        raise ValueError(f"{where}: {exc}") from None
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None


def _type_of(table: Mapping[str, Any], allowed: Sequence[str], where: str) -> str:
    kind = table.get("type")
    if not isinstance(kind, str) or kind not in allowed:
        got = "missing" if kind is None else repr(kind)
        raise ValueError(f"{where} type must be one of {', '.join(map(repr, allowed))}; "
                         f"got {got}")
    return kind


def build_bridge(table: Mapping[str, Any], base_dir: str | os.PathLike[str] | None = None,
                 where: str = "[bridge]") -> Any:
    """Build the bridge of a ``[bridge]`` table: ``bridges.<type>(**other keys)``.

    Paths (the ``M``, ``K``, ``C`` Matrix Market files of ``from_matrices``)
    resolve against ``base_dir``.

    Raises
    ------
    ValueError
        Unknown type or key, text where a number is expected, or any value the
        factory refuses (the message starts with ``where``).
    """
    kind = _type_of(table, BRIDGE_TYPES, where)
    kw = {k: v for k, v in table.items() if k != "type"}
    for k in BRIDGE_PATH_KEYS.get(kind, ()):
        if isinstance(kw.get(k), str):
            kw[k] = str(resolve_path(kw[k], base_dir, f"{where} {k}"))
    return _call_factory(getattr(bridges, _BRIDGE_FACTORIES.get(kind, kind)), kw,
                         f"{where} ({kind})")


def vehicle_file(table: Mapping[str, Any], base_dir: Any, where: str) -> Path | None:
    """The vehicle TOML file a vehicle table names, or ``None`` if it names none.

    Parameters
    ----------
    table : mapping
        A vehicle table: ``file = "truck.toml"``, or ``type = "load"`` with a
        ``name_or_path`` ending in ``.toml`` (a library name is no file).
    base_dir : path-like or None
        Folder of the file holding the table (relative paths resolve against it).
    where : str
        Key path for messages.

    Returns
    -------
    pathlib.Path or None
    """
    if "file" in table:
        return resolve_path(table["file"], base_dir, f"{where} file")
    if table.get("type") == "load":
        ref = table.get("name_or_path")
        if isinstance(ref, str) and ref.endswith(".toml"):
            return resolve_path(ref, base_dir, f"{where} name_or_path")
    return None


def build_vehicle(table: Mapping[str, Any], base_dir: str | os.PathLike[str] | None = None,
                  where: str = "[vehicle]") -> Any:
    """Build the vehicle of a vehicle table (placement keys already removed).

    Either ``type`` (a key of :data:`VEHICLE_TYPES`) and that factory's keyword
    arguments, or ``file`` alone: a vehicle TOML file resolved against
    ``base_dir`` (``type = "load"`` with ``name_or_path`` is the same).

    Raises
    ------
    ValueError
        Unknown type or key, a missing file, or a value the factory refuses.
    """
    path = vehicle_file(table, base_dir, where)
    if "file" in table:
        extra = sorted(set(table) - {"file"})
        if extra:
            raise ValueError(f"{where}: with 'file' only the placement keys are allowed; "
                             f"unknown key(s) {extra}")
        return vehicles.load(path)
    kind = _type_of(table, VEHICLE_TYPES, where)
    kw = {k: v for k, v in table.items() if k != "type"}
    if path is not None:
        kw["name_or_path"] = path
    return _call_factory(getattr(vehicles, kind), kw, f"{where} ({kind})")


#: ``type`` of a ``[[bumps]]`` table -> road feature class (no ``type``: a Bump)
ROAD_FEATURE_TYPES = {"bump": Bump, "joint_step": JointStep, "joint_gap": JointGap,
                      "settlement_dip": SettlementDip}


def build_bump(table: Mapping[str, Any], where: str = "bumps[0]") -> Any:
    """Build a road feature from a ``[[bumps]]`` table (numbers, not text): a
    :class:`vbi_backends.Bump`, or with ``type = "joint_step" | "joint_gap" |
    "settlement_dip"`` a :class:`~vbi_backends.JointStep`, :class:`~vbi_backends.JointGap`
    or :class:`~vbi_backends.SettlementDip` (the other keys: its arguments).

    Raises
    ------
    ValueError
        Unknown type or key, text where a number is expected (``length = "0.5"``),
        or a value the feature refuses.
    """
    if not isinstance(table, Mapping):
        raise ValueError(f"{where} must be a table; got {table!r}")
    kw = dict(table)
    kind = kw.pop("type", "bump")
    if kind not in ROAD_FEATURE_TYPES:
        raise ValueError(f"{where} type must be one of "
                         f"{', '.join(map(repr, ROAD_FEATURE_TYPES))}; got {kind!r}")
    return _call_factory(ROAD_FEATURE_TYPES[kind], kw, f"{where} ({kind})"
                         if kind != "bump" else where)


def build_speed_profile(table: Mapping[str, Any], where: str = "speed_profile",
                        v0: float | None = None) -> Any:
    """Build a :class:`vbi_backends.SpeedProfile` from a ``speed_profile`` table.

    Forms (``type`` optional for the first two, inferred from the keys):

    * ``{t = [...], v = [...]}`` or ``type = "table"``: a ``(t, v)`` table (s, m/s,
      :meth:`SpeedProfile.table`);
    * ``{v0, v1, distance | duration, t_start}`` or ``type = "ramp"``:
      :meth:`SpeedProfile.ramp` (``v0`` defaults to the pass's ``speed``);
    * ``type = "constant_acceleration"``, ``a`` (m/s^2, signed: < 0 brakes), optional
      ``v1`` (final speed, m/s; default 0 when braking, required when ``a > 0``) and
      ``t_start`` (s, when the acceleration starts; default 0): from the pass's speed
      ``v0`` at constant ``a`` until ``v1``, then constant ``v1``.

    Parameters
    ----------
    table : mapping
        The ``speed_profile`` table.
    where : str
        Key path for messages.
    v0 : float, optional
        The pass's speed at ``t = 0`` (m/s): the start of ``ramp`` (without ``v0``) and
        ``constant_acceleration``.

    Raises
    ------
    ValueError
        Not a table, unknown key or ``type``, text where a number is expected, an
        acceleration whose sign cannot reach ``v1``, or a value the profile refuses
        (braking to a negative speed), naming ``where`` and the key.
    """
    if not isinstance(table, Mapping):
        raise ValueError(f"{where} must be a table; got {table!r}")
    kw = dict(table)
    kind = kw.pop("type", "table" if ("t" in kw or "v" in kw) else "ramp")
    if kind == "table":
        return _call_factory(SpeedProfile.table, kw, where)
    if kind == "ramp":
        if "v0" not in kw and v0 is not None:
            kw["v0"] = v0
        return _call_factory(SpeedProfile.ramp, kw, where)
    if kind == "constant_acceleration":
        return _constant_acceleration(kw, where, v0)
    raise ValueError(f"{where} type must be 'table', 'ramp' or 'constant_acceleration'; "
                     f"got {kind!r}")


def _constant_acceleration(kw: dict[str, Any], where: str, v0: float | None) -> Any:
    """``speed_profile = {type = "constant_acceleration", a, v1, t_start}`` (see
    :func:`build_speed_profile`)."""
    extra = set(kw) - {"a", "v1", "t_start"}
    if extra:
        raise ValueError(f"{where}: unknown key(s) {sorted(extra)} for type "
                         "'constant_acceleration'; allowed: 'a', 'v1', 't_start'")
    if v0 is None:
        raise ValueError(f"{where}: type 'constant_acceleration' needs the pass's speed "
                         "(key 'speed', m/s) as its initial speed")
    vals = {}
    for key, default in (("a", None), ("v1", None), ("t_start", 0.0)):
        v = kw.get(key, default)
        if v is None:
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"{where} {key} must be a finite number; got {v!r}")
        vals[key] = float(v)
    if "a" not in vals or vals["a"] == 0:
        raise ValueError(f"{where} a (m/s^2, nonzero; < 0 brakes) is required; "
                         f"got {kw.get('a')!r}")
    a = vals["a"]
    if "v1" not in vals and a > 0:
        raise ValueError(f"{where} v1 (final speed, m/s) is required when a > 0")
    v1 = vals.get("v1", 0.0)
    if v1 < 0:
        raise ValueError(f"{where} v1 = {v1:g} m/s < 0: braking to a negative speed is not "
                         "allowed (v1 = 0 stops the vehicle; travel in -x is direction = -1)")
    if (v1 - v0) * a <= 0:
        raise ValueError(f"{where} a = {a:g} m/s^2 cannot take the speed from {v0:g} to "
                         f"v1 = {v1:g} m/s (a < 0 brakes to a lower v1, a > 0 to a higher)")
    return SpeedProfile.ramp(v0, v1, duration=(v1 - v0) / a, t_start=vals["t_start"])
