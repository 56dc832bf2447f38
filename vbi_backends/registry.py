"""One builder layer for both front doors: ``vbi run`` scenarios and ``vbi study`` files.

Both file formats name their models through this module, with the same key
names and the same rules:

* bridges: ``type`` = a key of :data:`BRIDGE_TYPES` plus that factory's
  keyword arguments (:func:`build_bridge`);
* vehicles: ``type`` = a key of :data:`VEHICLE_TYPES` plus its keyword
  arguments, or ``file = "truck.toml"`` (a vehicle TOML file,
  :func:`vbi_backends.vehicles.load`) (:func:`build_vehicle`);
* road spectra: ``class`` (ISO 8608), ``gd0`` (with ``w``, ``n0``, ``n_min``,
  ``n_max``) or a ``psd`` table (:func:`road_psd`);
* road descriptions (the ``coherence`` of :func:`roadsurf.tracks`): one of
  :data:`DESCRIPTIONS` or the path of a coherence fit file written by
  ``roadsurf fit-coherence -o fit.json`` (:func:`road_coherence`); with a
  measured left/right pair (``[road] measured``) also :data:`MEASURED_DESCRIPTIONS`
  (:func:`measured_road`, :func:`measured_lines`);
* road files (``vbi run`` ``[road] file``): roadsurf's own profile / tracks
  NPZ, CSV or JSON files, or an NPZ with arrays ``x``, ``z`` (and ``y``)
  (:func:`read_road_file`);
* metrics of a study task: :data:`METRICS`;
* the generated road: one track per wheel path (:func:`wheel_paths`) over
  :func:`road_length`.

Relative paths in a file resolve against the folder of the file that names
them (:func:`resolve_path`), never against the working directory.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import inspect
import json
import math
import os
import zipfile
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

import roadsurf as rs
from roadsurf.checks import check_finite_array
from roadsurf.files import read_json

from . import bridges, vehicles
from .plan import ROAD_MARGIN, road_length, wheel_paths  # their home: vbi_backends.plan
from .scenario import Bump, JointGap, JointStep, SettlementDip, SpeedProfile

__all__ = [
    "BRIDGE_TYPES",
    "DESCRIPTIONS",
    "MEASURED_DESCRIPTIONS",
    "MEASURED_PATH_TOLERANCE",
    "METRICS",
    "MIN_SPEED",
    "ROAD_FEATURE_TYPES",
    "ROAD_MARGIN",
    "ROAD_SPECTRUM_KEYS",
    "VEHICLE_TYPES",
    "MeasuredRoad",
    "analyse_measured",
    "build_bridge",
    "build_bump",
    "build_speed_profile",
    "build_vehicle",
    "callable_identity",
    "check_speed",
    "file_digest",
    "inline_psd_file",
    "input_files",
    "is_fit_file",
    "measured_lines",
    "measured_psd",
    "measured_road",
    "read_measured",
    "read_psd_file",
    "read_road_file",
    "resolve_path",
    "road_coherence",
    "road_length",
    "road_psd",
    "table_digest",
    "vehicle_digest",
    "wheel_paths",
]

#: Built-in road surface descriptions (``coherence=`` of :func:`roadsurf.tracks`).
#: A description may also be the path of a coherence fit file (``*.json``).
DESCRIPTIONS: tuple[str, ...] = ("identical", "independent", "isotropic", "surface")

#: Road descriptions built from a measured left/right pair (``[road] measured``):
#: ``"measured"`` is the file itself, ``"measured-fit"`` its statistical twin
#: (:func:`measured_road`).
MEASURED_DESCRIPTIONS: tuple[str, ...] = ("measured", "measured-fit")

#: Largest distance (m) between a measured line and the wheel path it is used for
#: when the file's offsets are matched to the wheel paths (:func:`measured_lines`).
MEASURED_PATH_TOLERANCE = 0.05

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
_BRIDGE_PATH_KEYS: dict[str, tuple[str, ...]] = {"from_matrices": ("M", "K", "C"),
                                                 "opensees": ("script",),
                                                 "ospgrillage": ("file",)}

#: Vehicle factories by file ``type`` (functions of :mod:`vbi_backends.vehicles`).
VEHICLE_TYPES: tuple[str, ...] = ("h20_44", "half_car", "hs20_44", "load", "moving_force",
                                  "quarter_car", "sprung_mass")

#: Keys of a road spectrum table (``[road]`` of a study or a generated scenario road).
ROAD_SPECTRUM_KEYS: tuple[str, ...] = (
    "class", "gd0", "iri", "w", "n0", "n_min", "n_max", "psd")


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


# ----------------------------------------------------------------------------
# Paths and digests
# ----------------------------------------------------------------------------

def resolve_path(value: Any, base_dir: str | os.PathLike[str] | None, where: str) -> Path:
    """The path ``value`` named in a file, resolved against that file's folder.

    Parameters
    ----------
    value : str or path-like
        The path as written (``~`` is expanded); absolute paths are kept.
    base_dir : path-like or None
        Folder of the file that names the path (``None``: the working directory).
    where : str
        Key name used in the error message.

    Raises
    ------
    ValueError
        If ``value`` is not a non-empty string or path.
    """
    if isinstance(value, bool) or not isinstance(value, (str, os.PathLike)) or not str(value):
        raise ValueError(f"{where} must be a file path (text); got {value!r}")
    p = Path(os.path.expanduser(os.fspath(value)))
    if p.is_absolute() or base_dir is None:
        return p
    return Path(base_dir) / p


def file_digest(path: str | os.PathLike[str], where: str = "file") -> str:
    """SHA-256 of a file's bytes (``ValueError`` naming ``where`` if it cannot be read)."""
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError as exc:
        raise ValueError(f"{where}: cannot read {str(path)!r}: "
                         f"{exc.strerror or exc}") from None


def _jsonable(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, float):
        return repr(value)           # exact, and inf/nan are text
    return value


def vehicle_digest(vehicle: Any) -> str:
    """SHA-256 of a vehicle's resolved parameters (its :class:`VehicleSpec`, exact floats)."""
    text = json.dumps(_jsonable(vehicle.spec), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def callable_identity(fn: Callable[..., Any]) -> dict[str, str]:
    """``{"name": "module:qualname", "source": sha256 of its source}`` (source "" if unknown)."""
    name = f"{getattr(fn, '__module__', '?')}:{getattr(fn, '__qualname__', repr(fn))}"
    try:
        src = inspect.getsource(fn)
    except (OSError, TypeError):
        src = ""
    return {"name": name, "source": hashlib.sha256(src.encode()).hexdigest() if src else ""}


# ----------------------------------------------------------------------------
# Bridges and vehicles
# ----------------------------------------------------------------------------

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
    for k in _BRIDGE_PATH_KEYS.get(kind, ()):
        if isinstance(kw.get(k), str):
            kw[k] = str(resolve_path(kw[k], base_dir, f"{where} {k}"))
    return _call_factory(getattr(bridges, _BRIDGE_FACTORIES.get(kind, kind)), kw,
                         f"{where} ({kind})")


def _vehicle_file(table: Mapping[str, Any], base_dir: Any, where: str) -> Path | None:
    """The vehicle TOML file a vehicle table names (``file``, or ``type = "load"``)."""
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
    path = _vehicle_file(table, base_dir, where)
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


# ----------------------------------------------------------------------------
# Roads
# ----------------------------------------------------------------------------

def road_psd(table: Mapping[str, Any]) -> Any:
    """The :class:`roadsurf.RoadPSD` of a road table (keys :data:`ROAD_SPECTRUM_KEYS`).

    Exactly one of ``class`` (ISO 8608 ``"A"``..``"H"``), ``gd0`` (m^3, with
    optional ``w``, ``n0``, ``n_min``, ``n_max``), ``iri`` (m/km: the ISO 8608
    spectrum with those ``w``/band whose ensemble-mean IRI is that value,
    :meth:`roadsurf.ISO8608.from_iri`) or ``psd`` (a spectrum file's table,
    :func:`inline_psd_file`, or a table in the format of
    :meth:`roadsurf.RoadPSD.to_dict`).

    Raises
    ------
    ValueError
        None or several of them, or a spectrum roadsurf refuses.
    """
    given = [k for k in ("class", "gd0", "iri", "psd") if k in table]
    if len(given) != 1:
        raise ValueError("give exactly one of 'class' (ISO 8608 'A'..'H'), 'gd0' (m^3), "
                         "'iri' (expected IRI, m/km, of an ISO 8608 spectrum) or 'psd' (a "
                         f"spectrum table); got {given or 'none'}")
    kw = {k: table[k] for k in ("w", "n0", "n_min", "n_max") if k in table}
    if "psd" in table:
        if not isinstance(table["psd"], Mapping):
            raise ValueError(f"psd must be a table with a 'type' or a spectrum file "
                             f"\"psd.json\" (read_psd_file); got {table['psd']!r}")
        if kw:
            raise ValueError(f"{next(iter(kw))!r} cannot be combined with 'psd' (put it "
                             "inside the psd table)")
        return rs.psd_from_dict(dict(table["psd"]))
    if "class" in table:
        return rs.ISO8608(str(table["class"]), **kw)
    if "iri" in table:
        return rs.ISO8608.from_iri(table["iri"], **kw)
    return rs.ISO8608(gd0=table["gd0"], **kw)


def read_psd_file(path: Any, base_dir: str | os.PathLike[str] | None = None,
                  where: str = "[road] psd") -> dict[str, Any]:
    """The spectrum table in a JSON file: :meth:`roadsurf.RoadPSD.to_dict` of any
    spectrum, as ``vbi measured --psd`` writes it (read by :func:`roadsurf.psd_from_dict`).

    Raises
    ------
    ValueError
        A missing file, not JSON, or not a spectrum (naming ``where`` and the file).
    """
    p = resolve_path(path, base_dir, where)
    if not p.is_file():
        raise ValueError(f"{where}: spectrum file {str(p)!r} not found")
    try:
        table = read_json(p)
        rs.psd_from_dict(dict(table))
    except ValueError as exc:
        raise ValueError(f"{where}: {str(p)!r} is not a spectrum file ({exc})") from None
    return table


def inline_psd_file(table: Mapping[str, Any], base_dir: str | os.PathLike[str] | None = None,
                    where: str = "[road] psd") -> dict[str, Any]:
    """A copy of a road table in which ``psd = "file.json"`` is replaced by the file's
    spectrum table (:func:`read_psd_file`), so the table holds the spectrum itself."""
    out = dict(table)
    if isinstance(out.get("psd"), str):
        out["psd"] = read_psd_file(out["psd"], base_dir, where)
    return out


def is_fit_file(description: Any) -> bool:
    """Whether a road description names a coherence fit file (a ``.json`` path)."""
    return isinstance(description, str) and description.lower().endswith(".json")


def road_coherence(description: Any, base_dir: str | os.PathLike[str] | None = None,
                   where: str = "coherence") -> Any:
    """The ``coherence=`` argument of :func:`roadsurf.tracks` for a road description.

    Parameters
    ----------
    description : str
        One of :data:`DESCRIPTIONS`, or the path of a coherence fit file
        (``roadsurf fit-coherence -o fit.json``, :meth:`roadsurf.CoherenceFit.to_json`),
        resolved against ``base_dir``.

    Returns
    -------
    str or roadsurf.CoherenceFit

    Raises
    ------
    ValueError
        Unknown description, or a fit file that is missing or not a fit.
    """
    if isinstance(description, str) and description in DESCRIPTIONS:
        return description
    if not is_fit_file(description):
        raise ValueError(f"{where} must be one of {', '.join(map(repr, DESCRIPTIONS))} or a "
                         f"coherence fit file (*.json); got {description!r}")
    p = resolve_path(description, base_dir, where)
    if not p.is_file():
        raise ValueError(f"{where}: coherence fit file {str(p)!r} not found")
    try:
        return rs.CoherenceFit.read(p)  # the one fit-file loader: names the file and the key
    except ValueError as exc:
        why = str(exc).removeprefix(f"{p}: ")  # the key at fault and what is allowed
        raise ValueError(f"{where}: {str(p)!r} is not a coherence fit file ({why})") from None


def read_road_file(path: str | os.PathLike[str], where: str = "[road] file") -> Any:
    """Read a road file for a scenario: what roadsurf writes, or a plain ``x, z[, y]`` NPZ.

    Accepted: a roadsurf tracks file (``x_m, z0_m, z1_m, ...`` as NPZ, CSV or
    JSON; :meth:`roadsurf.Tracks.load`), a roadsurf profile file (``x_m, z_m``;
    :meth:`roadsurf.Profile.load`), a roadsurf surface (``.npz``/``.crg``;
    :meth:`roadsurf.Surface.load`), or an NPZ with arrays ``x`` (nx,), ``z``
    ((nx,) or (n_tracks, nx)) and, for tracks, ``y`` (n_tracks,).

    Raises
    ------
    ValueError
        Missing file, unknown suffix, or a file none of the readers accepts
        (the message names the file and each reader's reason).
    """
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"{where}: road file {str(p)!r} not found")
    suffix = p.suffix.lower()
    if suffix not in (".npz", ".csv", ".json", ".crg", ".erd"):
        raise ValueError(f"{where}: road file {str(p)!r} must be .npz, .csv, .json, .crg "
                         "or .erd")
    if suffix == ".erd":  # UMTRI ERD: one channel -> profile, several -> tracks (offsets)
        try:
            return rs.read_road(p)
        except ValueError as exc:
            raise ValueError(f"{where}: cannot read road file {str(p)!r} ({exc})") from None
    if suffix == ".npz":
        plain = _read_plain_npz(p, where)
        if plain is not None:
            return plain
    readers: list[tuple[str, Callable[[Any], Any]]] = [
        ("tracks", rs.Tracks.load), ("profile", rs.Profile.load)]
    if suffix in (".npz", ".crg"):
        readers.append(("surface", rs.Surface.load))
    reasons = []
    for kind, reader in readers:
        try:
            return reader(p)
        except (ValueError, KeyError, OSError, EOFError, zipfile.BadZipFile) as exc:
            reasons.append(f"as {kind}: {exc}")
    raise ValueError(f"{where}: cannot read road file {str(p)!r} (" + "; ".join(reasons) + ")")


def _read_plain_npz(p: Path, where: str) -> Any:
    """An NPZ with arrays ``x``, ``z`` (and ``y``), or ``None`` if it has no ``x``/``z``."""
    try:
        with np.load(p, allow_pickle=False) as z:
            if "x" not in z.files or "z" not in z.files:
                return None
            road = SimpleNamespace(x=np.asarray(z["x"], dtype=float),
                                   z=np.asarray(z["z"], dtype=float))
            if "y" in z.files:
                road.y = np.asarray(z["y"], dtype=float)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise ValueError(f"{where}: {str(p)!r} is not a readable NPZ file "
                         f"({exc or type(exc).__name__})") from None
    return road


# ----------------------------------------------------------------------------
# Measured left/right pairs (``[road] measured``)
# ----------------------------------------------------------------------------

#: A drop of the 1/3-octave PSD by more than this factor from one band to the next
#: ends the measured content band (a road spectrum falls by ~1.6 per band for
#: w = 2; a synthesised pair's empty band above its n_max sits >= 1e6 lower).
_CLIFF = 1e-3
#: Below the largest band, a band more than 10 times BELOW the band above it ends the
#: content band (towards low n a road spectrum rises; a synthesised pair below its
#: n_min holds only window leakage, and a profiler's high-pass cut is not road either).
_CLIFF_LOW = 0.1


@dataclasses.dataclass(frozen=True, eq=False)
class MeasuredRoad:
    """A measured left/right profile pair and its statistics (:func:`analyse_measured`).

    Attributes
    ----------
    tracks : roadsurf.Tracks
        The pair as read (2 lines; ``y`` the file's offsets, m).
    psd : roadsurf.TabulatedPSD
        Mean of the two lines' Welch PSDs, 1/3-octave averaged, over the content
        band (``psd.band``), m^3.
    classification : tuple of roadsurf.Classification
        ISO 8608 class of each line (:func:`roadsurf.classify`).
    iri : ndarray, shape (2,)
        IRI of each line, m/km (:func:`roadsurf.iri`).
    hri, mri : float
        Half-car and mean roughness index of the pair, m/km.
    coherence : roadsurf.CoherenceFit
        Coherence model fitted to the pair's Welch coherence over ``psd.band``
        with weights from the model (:func:`_fit_measured_coherence`).
    separation : float
        Lateral distance between the lines, m.
    nperseg : int
        Welch segment length (samples) of the PSD and coherence estimates.
    """

    tracks: Any
    psd: Any
    classification: tuple[Any, ...]
    iri: np.ndarray
    hri: float
    mri: float
    coherence: Any
    separation: float
    nperseg: int


def _band_average(n: np.ndarray, gd: np.ndarray) -> tuple[np.ndarray, ...]:
    """1/3-octave band means: (effective n = geometric mean of the bins, mean gd,
    lowest bin, highest bin) per band holding at least one bin."""
    k = np.round(3.0 * np.log2(n / rs.ISO_N0)).astype(int)
    out = [[], [], [], []]
    for band in np.unique(k):
        sel = k == band
        for lst, v in zip(out, (np.exp(np.mean(np.log(n[sel]))), np.mean(gd[sel]),
                                n[sel][0], n[sel][-1])):
            lst.append(v)
    return tuple(np.asarray(v) for v in out)


def measured_psd(x: Any, z: Any, nperseg: int) -> Any:
    """The spectrum of measured lines as a :class:`roadsurf.TabulatedPSD` over their content band.

    The Welch PSDs of the lines (:func:`roadsurf.estimate_psd`, segments of
    ``nperseg`` samples) are averaged, then averaged in 1/3-octave bands (the
    ISO 8608 practice; the table point of a band is the geometric mean of its
    bins). The content band starts at 4 frequency bins (below, the Hann main
    lobe and the per-segment detrend bias the estimate), or higher, at the
    lowest band below the largest one that is not 10 times below the band
    above it; it ends at 0.8 Nyquist or at the first band whose level drops
    below ``1e-3`` times the band before it (no road falls that fast: the pair
    has no content there, as above the ``n_max`` of a synthesised pair),
    whichever comes first.

    Parameters
    ----------
    x : array_like, shape (nx,)
        Uniform positions, m.
    z : array_like, shape (n_lines, nx)
        Heights, m.
    nperseg : int
        Welch segment length, samples.

    Returns
    -------
    roadsurf.TabulatedPSD
        Band from the lowest bin of the first band kept to the last bin of the
        last band whose estimate is at least ``1e-3`` times that band's mean.

    Raises
    ------
    ValueError
        Fewer than 2 bands with content.
    """
    xa = np.asarray(x, dtype=float)
    zz = np.atleast_2d(np.asarray(z, dtype=float))
    ests = [rs.estimate_psd(xa, zi, nperseg=nperseg) for zi in zz]
    n, gd = ests[0][0], np.mean([g for _, g in ests], axis=0)
    dx = (xa[-1] - xa[0]) / (xa.size - 1)
    keep = (n >= 4.0 / (nperseg * dx)) & (n <= 0.8 * 0.5 / dx) & (gd > 0)
    if np.count_nonzero(keep) < 2:
        keep[:] = False          # nothing resolved: refused below
    nb, gb, lo, hi = _band_average(n[keep], gd[keep])
    drop = np.flatnonzero(gb[1:] < _CLIFF * gb[:-1])
    last = int(drop[0]) if drop.size else nb.size - 1
    first = int(np.argmax(gb[:last + 1])) if nb.size else 0
    while first > 0 and gb[first - 1] >= _CLIFF_LOW * gb[first]:
        first -= 1
    if nb.size == 0 or last - first < 1:
        raise ValueError(f"the measured pair has fewer than 2 resolved 1/3-octave bands "
                         f"(length {xa[-1] - xa[0]:g} m, dx {dx:g} m): use a longer pair")
    # the band ends at the last bin of the last band still above the cliff
    nk, gk = n[keep], gd[keep]
    top = nk[(nk >= lo[last]) & (nk <= hi[last]) & (gk >= _CLIFF * gb[last])]
    return rs.TabulatedPSD(nb[first:last + 1], gb[first:last + 1], n_min=float(lo[first]),
                           n_max=float(max(top[-1], nb[last])))


def analyse_measured(road: Any, *, model: str = "bessel") -> MeasuredRoad:
    """PSD, ISO class, IRI/HRI/MRI and fitted coherence of a measured pair.

    Parameters
    ----------
    road : roadsurf.Tracks
        Two lines (left/right profiles) at distinct offsets ``y``, m.
    model : str
        Coherence model fitted (:func:`roadsurf.coherence_models`).

    Notes
    -----
    Both Welch estimates use segments of the largest power of two <= nx/8
    samples (>= 15 averages). The coherence is fitted only over the content
    band of :func:`measured_psd`: where a pair has no power (above the
    ``n_max`` of a synthesised pair) the Welch coherence is that of the window
    leakage (~0.6 for an isotropic pair whose true coherence there is 0), and
    ``fit_coherence``'s default range (to 0.8 Nyquist) then reports
    max/rms errors near 0.9/0.6 for every model. Even in band, the fit's
    ``max_error``/``rms_error`` measure the Welch scatter (sigma ~
    ``1/sqrt(2 K)``), not the model error.

    Raises
    ------
    ValueError
        Not a two-line Tracks, coincident lines, or too short a pair.
    """
    if not isinstance(road, rs.Tracks) or road.n_tracks != 2:
        got = f"{road.n_tracks} lines" if isinstance(road, rs.Tracks) else type(road).__name__
        raise ValueError(f"road must be a measured left/right pair (Tracks with 2 lines); "
                         f"got {got}")
    sep = float(abs(road.y[1] - road.y[0]))
    if sep <= 0:
        raise ValueError(f"road: the two lines must be at different offsets; got {road.y}")
    nperseg = 2 ** math.floor(math.log2(max(road.nx // 8, 8)))
    psd = measured_psd(road.x, road.z, nperseg)
    fit = _fit_measured_coherence(road, sep, psd.band, nperseg, model)
    return MeasuredRoad(
        tracks=road, psd=psd,
        classification=tuple(rs.classify(road.x, zi) for zi in road.z),
        iri=np.asarray(rs.iri(road), dtype=float), hri=float(rs.hri(road)),
        mri=float(rs.mri(road)), coherence=fit, separation=sep, nperseg=nperseg)


def _fit_measured_coherence(road: Any, sep: float, band: tuple[float, float], nperseg: int,
                            model: str) -> Any:
    """The coherence model fitted to a pair's Welch coherence over ``band``
    (:func:`roadsurf.fit_coherence` with ``measured=``: content bins only, weights
    from the model's coherence)."""
    return rs.fit_coherence(b=sep, model=model, measured=(road.x, road.z[0], road.z[1]),
                            n=list(band), nperseg=nperseg)


def read_measured(path: str | os.PathLike[str], offsets: Any = None,
                  where: str = "[road] measured") -> Any:
    """Read a measured left/right pair (ERD, CSV, NPZ or JSON tracks file) as Tracks.

    Parameters
    ----------
    path : path-like
        Any tracks file :func:`roadsurf.read_road` reads.
    offsets : sequence of 2 floats, optional
        Lateral offsets ``[y_right, y_left]`` of the two lines, m (y positive to
        the left, so ``y_right < y_left``); required
        when the file has no ``offsets_m`` metadata (a foreign ERD file),
        overriding it otherwise.

    Raises
    ------
    ValueError
        Missing or unreadable file, or not exactly two lines (naming ``where``).
    """
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"{where}: measured road file {str(p)!r} not found")
    if offsets is not None:
        off = check_finite_array(f"{where} offsets", offsets, ndim=1)
        if off.shape != (2,) or not off[0] < off[1]:
            raise ValueError(f"{where} offsets must be [y_right, y_left] in m, right line "
                             f"first (y positive to the left, so y_right < y_left); got "
                             f"{list(offsets)!r}")
        offsets = off.tolist()
    try:
        road = rs.read_road(p, offsets=offsets)
    except ValueError as exc:
        hint = (" (give the two lines' offsets [y_right, y_left] in m: [road] "
                "measured_offsets or vbi measured --offsets)"
                if "offsets" in str(exc) else "")
        raise ValueError(f"{where}: cannot read {str(p)!r}: {exc}{hint}") from None
    if not isinstance(road, rs.Tracks) or road.n_tracks != 2:
        got = f"{road.n_tracks} lines" if isinstance(road, rs.Tracks) else type(road).__name__
        raise ValueError(f"{where}: {str(p)!r} must hold a left/right pair (2 lines); "
                         f"got {got}")
    return road


@functools.lru_cache(maxsize=4)
def _measured_cached(path: str, digest: str, offsets: tuple[float, ...] | None,
                     where: str) -> MeasuredRoad:
    try:
        return analyse_measured(read_measured(path, offsets, where))
    except ValueError as exc:
        msg = str(exc)
        raise ValueError(msg if msg.startswith(where) else f"{where}: {msg}") from None


def measured_road(path: str | os.PathLike[str], offsets: Any = None,
                  where: str = "[road] measured") -> MeasuredRoad:
    """:func:`analyse_measured` of the pair in ``path`` (:func:`read_measured`),
    cached per process by the file's path, bytes and ``offsets``."""
    off = None if offsets is None else tuple(float(v) for v in offsets)
    return _measured_cached(str(path), file_digest(path, where), off, where)


def measured_lines(road: Any, paths: Any, length: float,
                   where: str = "[road] measured") -> Any:
    """The measured lines used as the road under wheel paths ``paths``.

    Rule: if every wheel path has a measured line within
    :data:`MEASURED_PATH_TOLERANCE` of it, that line is used for it; otherwise,
    with exactly two wheel paths, the two lines are those paths in the same
    lateral order (the line of smaller ``y``, the right one, under the right
    wheel path; the file's offsets are then ignored). The road starts at the
    file's first sample (``x = 0``) and keeps the file's sampling; it is cut
    to the first sample at or beyond ``length``. Each line is then detrended
    (its least-squares line over that stretch removed): the grade, datum and
    cross-fall of a measured file are not roughness on a bridge deck (the PSD
    estimate detrends its segments likewise).

    Parameters
    ----------
    road : roadsurf.Tracks
        The measured lines.
    paths : array_like, shape (n_paths,)
        Wheel paths, m, ascending.
    length : float
        Road length needed, m.

    Returns
    -------
    roadsurf.Tracks
        ``y = paths``.

    Raises
    ------
    ValueError
        Paths that match no rule, or a file shorter than ``length``.
    """
    ys = np.asarray(paths, dtype=float)
    d = np.abs(ys[:, None] - road.y[None, :])
    if np.all(d.min(axis=1) <= MEASURED_PATH_TOLERANCE):
        idx = d.argmin(axis=1)
    elif ys.size == 2 == road.n_tracks:
        idx = np.argsort(road.y)
    else:
        raise ValueError(f"{where}: the study's {ys.size} wheel paths {ys.tolist()} m match "
                         f"neither the measured lines at {road.y.tolist()} m (within "
                         f"{MEASURED_PATH_TOLERANCE:g} m) nor the two-path rule")
    x = road.x - road.x[0]
    if x[-1] < length:
        raise ValueError(f"{where}: the measured road is {x[-1]:.6g} m long; the study "
                         f"needs {length:.6g} m (approach + deck + vehicle + margin)")
    k = int(np.searchsorted(x, length)) + 1
    return rs.Tracks(x=x[:k], y=ys, z=_detrend(x[:k], road.z[idx, :k]),
                     meta={"measured": True, "detrended": "linear"})


def _detrend(x: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Each row of ``z`` (n, nx) minus its least-squares line in ``x`` (m)."""
    xc = x - x.mean()
    slope = (z @ xc) / (xc @ xc)
    return z - z.mean(axis=1, keepdims=True) - slope[:, None] * xc[None, :]


# ----------------------------------------------------------------------------
# Files a study or scenario reads
# ----------------------------------------------------------------------------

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
    for k in _BRIDGE_PATH_KEYS.get(str(kind), ()):
        if isinstance(bridge.get(k), str):
            out[f"bridge.{k}"] = resolve_path(bridge[k], base_dir, f"[bridge] {k}")
    for i, tab in enumerate(vehicles):
        p = _vehicle_file(tab, base_dir, f"vehicles[{i}]")
        if p is not None:
            out[f"vehicles[{i}]"] = p
    for d in descriptions:
        if is_fit_file(d):
            out[f"description {d}"] = resolve_path(d, base_dir, "description")
    return out
