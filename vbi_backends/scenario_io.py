"""Scenario files: the TOML format read by ``vbi run`` (:func:`load_scenario`).

A file names a bridge, one or more vehicle passes, an optional road (a file or
generated with roadsurf for the run's road need, :func:`vbi_backends.plan.road_need`),
road features, :class:`~vbi_backends.Scenario` settings and backend options. Models
are built by :mod:`vbi_backends.builders` with the key names of study files;
relative paths resolve against the file's folder; a missing or misspelt key raises
``ValueError`` naming the key and the file. The format, key by key: docs/scenarios.md.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

import roadsurf as rs
from roadsurf.checks import check_finite_array, check_increasing, check_positive

from . import builders
from .motion import VehiclePass, run_in_approach
from .plan import generated_road_end, road_need
from .resources import check_crossing, check_road
from .scenario import Scenario

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["load_scenario", "scenario_from_dict"]

_TOP = {"name", "backend", "bridge", "vehicle", "passes", "road", "bumps", "settings",
        "options"}
_SETTINGS = {"approach", "dt", "gravity", "output_points", "envelopment", "tyre_patch",
             "extra_time",
             "retained_modes"}
_PLACEMENT = ("speed", "lane_offset", "start", "direction", "cg_height", "speed_profile")
_ROAD_GEN = {*builders.ROAD_SPECTRUM_KEYS, "seed", "dx", "coherence", "offsets"}


def _table(value: Any, where: str) -> dict[str, Any]:
    if not isinstance(value, Mapping):
        raise ValueError(f"{where} must be a table; got {value!r}")
    return dict(value)


def _vehicle_pass(spec: Any, where: str, base: Path) -> VehiclePass:
    spec = _table(spec, where)
    if "speed" not in spec and "speed_profile" not in spec:
        raise ValueError(f"{where}: missing key 'speed' (m/s) (or a speed_profile table)")
    kw = {k: spec.pop(k) for k in _PLACEMENT if k in spec}
    if "speed" in kw:
        kw["speed"] = builders.check_speed(f"{where} speed", kw["speed"])
    if "speed_profile" in kw:
        kw["profile"] = builders.build_speed_profile(kw.pop("speed_profile"),
                                                     f"{where} speed_profile", kw.get("speed"))
    veh = builders.build_vehicle(spec, base, where)
    try:
        return VehiclePass(veh, **kw)
    except ValueError as exc:           # direction, cg_height, speed vs profile: name the pass
        raise ValueError(f"{where}: {exc}") from None


def _road(spec: dict[str, Any], base: Path, where: str) -> Any:
    if "file" in spec:
        extra = set(spec) - {"file"}
        if extra:
            raise ValueError(f"{where}: unknown key(s) {sorted(extra)} with 'file'")
        return builders.read_road_file(builders.resolve_path(spec["file"], base,
                                                             f"{where} file"), f"{where} file")
    extra = set(spec) - _ROAD_GEN
    if extra:
        raise ValueError(f"{where}: unknown key(s) {sorted(extra)}; use 'file' or "
                         f"{sorted(_ROAD_GEN)}")
    return None


def scenario_from_dict(data: dict[str, Any], base_dir: str | Path = ".",
                       source: str = "scenario") -> tuple[Scenario, str, dict[str, Any]]:
    """Build ``(scenario, backend name, backend options)`` from a parsed scenario TOML.

    Parameters
    ----------
    data : dict
        The parsed file (format in the module docstring).
    base_dir : path
        Folder that relative file paths refer to (the scenario file's folder).
    source : str
        Name used in error messages.
    """
    base = Path(base_dir)
    extra = set(data) - _TOP
    if extra:
        raise ValueError(f"{source}: unknown key(s) {sorted(extra)}; allowed {sorted(_TOP)}")
    if "bridge" not in data:
        raise ValueError(f"{source}: missing table [bridge]")
    bridge = builders.build_bridge(_table(data["bridge"], f"{source}: [bridge]"), base,
                                   f"{source}: [bridge]")
    if ("vehicle" in data) == ("passes" in data):
        raise ValueError(f"{source}: give exactly one of [vehicle] or [[passes]]")
    specs = [data["vehicle"]] if "vehicle" in data else list(data["passes"])
    passes = []
    for i, s in enumerate(specs):
        where = f"{source}: [vehicle]" if "vehicle" in data else f"{source}: passes[{i}]"
        passes.append(_vehicle_pass(s, where, base))
    bumps = [builders.build_bump(b, f"{source}: bumps[{i}]")
             for i, b in enumerate(data.get("bumps", []))]
    settings = _table(data.get("settings", {}), f"{source}: [settings]")
    extra = set(settings) - _SETTINGS
    if extra:
        raise ValueError(f"{source}: [settings]: unknown key(s) {sorted(extra)}; allowed "
                         f"{sorted(_SETTINGS)}")
    name = str(data.get("name", source))
    road = None
    if "road" in data:
        where = f"{source}: [road]"
        spec = _table(data["road"], where)
        road = _road(spec, base, where)
        if road is None:
            road = _generate_road(spec, base, bridge, passes, bumps, settings, name, where)
    sc = Scenario(bridge=bridge, passes=passes, road=road, bumps=bumps, name=name,
                  **settings)
    backend = str(data.get("backend", "planar"))
    options = _table(data.get("options", {}), f"{source}: [options]")
    return sc, backend, options


def _check_offsets(value: Any, paths: np.ndarray, where: str) -> list[float]:
    """``[road] offsets``: increasing finite track offsets (m). A single offset is one
    profile under every wheel: accepted only when every wheel path is at that offset
    (one wheel path); the same profile under several wheel paths is
    ``coherence = "identical"``."""
    off = check_finite_array(where, value, ndim=1)
    if off.size == 0:
        raise ValueError(f"{where} must be a non-empty list of increasing lateral offsets "
                         f"(m); got {value!r}")
    check_increasing(where, off, unit="m, lateral offsets", hint=f"; got {value!r}")
    if off.size == 1 and not np.allclose(paths, off[0], rtol=0, atol=1e-9):
        raise ValueError(
            f"{where} = {value!r} is one profile, which every wheel would read, but the "
            f"wheel paths are at y = {paths.tolist()} m: give one offset per wheel path "
            f"(default: the wheel paths), or coherence = \"identical\" for the same "
            f"profile under every wheel")
    return off.tolist()


def _generate_road(spec: dict[str, Any], base: Path, bridge: Any, passes: list, bumps: list,
                   settings: dict, name: str, where: str) -> Any:
    """Generate the road of a ``[road]`` table with roadsurf (the study's rule)."""
    try:
        psd = builders.road_psd(builders.inline_psd_file(spec, base, f"{where} psd"))
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    coherence = builders.road_coherence(spec.get("coherence", "isotropic"), base,
                                        f"{where} coherence")
    smooth = Scenario(bridge=bridge, passes=passes, bumps=bumps, name=name, **settings)
    if "approach" not in settings:  # a rough road: the run-in rule, as studies do
        smooth = Scenario(bridge=bridge, passes=passes, bumps=bumps, name=name,
                          approach=run_in_approach(smooth.passes), **settings)
    need = road_need(smooth)
    if need.x0 < 0:
        raise ValueError(f"{where}: generated roads start at x = 0; a pass (with half its "
                         f"tyre patch) starts at {need.x0:g} m")
    dx = check_positive(f"{where} dx (m)", spec.get("dx", 0.05))
    length = generated_road_end(smooth, need)
    paths = np.asarray(need.paths)
    offsets = paths.tolist() if spec.get("offsets") is None else \
        _check_offsets(spec["offsets"], paths, f"{where} offsets")
    try:
        check_crossing(smooth)                       # before the road is drawn
        check_road(length, dx, len(offsets))
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    if len(offsets) == 1:
        return rs.profile(psd, length=length, dx=dx, seed=spec.get("seed"))
    return rs.tracks(psd, offsets=list(offsets), length=length, dx=dx, coherence=coherence,
                     seed=spec.get("seed"))


def load_scenario(path: str | Path) -> tuple[Scenario, str, dict[str, Any]]:
    """Read a scenario TOML file: returns ``(scenario, backend name, backend options)``.

    Relative paths in the file resolve against the file's folder.
    """
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"scenario file {str(p)!r} not found")
    try:
        with open(p, "rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"{p}: malformed TOML: {e}") from None
    except UnicodeDecodeError as e:
        raise ValueError(f"{p}: not a TOML text file (not UTF-8: byte {e.start})") from None
    return scenario_from_dict(data, p.parent, str(p))
