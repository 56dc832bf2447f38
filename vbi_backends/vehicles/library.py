"""Standard vehicles, stored as TOML data in ``vbi_backends/vehicles/data``.

A vehicle file lists rigid ``[[body]]`` tables (name, mass, ``x``, optional pitch and roll
inertias), suspension ``[[spring]]`` tables between two bodies, tyres in ``[[wheel]]`` tables
(``kt``, ``ct``, optional contact patch and dual tyres), fifth wheels in ``[[hitch]]`` and
walking-beam tandems / tridems in ``[[axle_group]]``; a moving-force load model has no
``[[body]]`` and gives a ``force`` (N) per wheel. :func:`load` reads a library name or a
file, :func:`from_dict` a parsed table; a key error names the file and the key
(``ValueError``). The factories (:func:`h20_44`, :func:`half_car`, :func:`quarter_car`,
:func:`sprung_mass`, :func:`moving_force`, ...) take their parameters by keyword.

The file format (every key, with units), the load sharing of axle groups and the library's
vehicles with their data sources: docs/vbi.md, sections "Vehicles" and "TOML vehicle
format".
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from roadsurf.checks import check_finite_array, check_positive, check_range

from .model import BodySpec, HitchSpec, SpringSpec, Vehicle, VehicleSpec, WheelSpec, build

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "available",
    "from_dict",
    "h20_44",
    "half_car",
    "hs20_44",
    "load",
    "moving_force",
    "quarter_car",
    "sprung_mass",
]


def available() -> list[str]:
    """Names of the vehicles shipped as data (usable with :func:`load`)."""
    files = resources.files("vbi_backends.vehicles").joinpath("data")
    return sorted(p.name[:-5] for p in files.iterdir() if p.name.endswith(".toml"))


def _get(d: Mapping[str, Any], key: str, where: str, default: Any = ...) -> Any:
    if key in d:
        return d[key]
    if default is ...:
        raise ValueError(f"{where}: missing key {key!r}")
    return default


def _num(d: Mapping[str, Any], key: str, where: str, default: Any = ...) -> Any:
    v = _get(d, key, where, default)
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f"{where}: key {key!r} must be a number, got {v!r}")
    return float(v)


def _ys(d: Mapping[str, Any], where: str) -> list[float]:
    y = _get(d, "y", where, 0.0)
    ys = y if isinstance(y, list) else [y]
    for v in ys:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ValueError(f"{where}: key 'y' must be a number or a list of numbers, "
                             f"got {y!r}")
    return [float(v) for v in ys]


def _wheel_specs(w: Mapping[str, Any], where: str, dual_tyres: bool) -> list[WheelSpec]:
    """The tyres of one ``[[wheel]]`` table (one per ``y``; two per ``y`` for duals)."""
    unknown = set(w) - {"body", "x", "y", "kt", "ct", "patch_length", "patch_width", "dual",
                        "force"}
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {sorted(unknown)}")
    if "force" in w:
        body, x, kt, ct = "", _num(w, "x", where, 0.0), math.inf, 0.0
    else:
        body, x = str(_get(w, "body", where)), _num(w, "x", where, 0.0)
        kt, ct = _num(w, "kt", where), _num(w, "ct", where, 0.0)
    length = _num(w, "patch_length", where, 0.0)
    width = _num(w, "patch_width", where, 0.0)
    dual = w.get("dual")
    if dual is not None and not isinstance(dual, Mapping):
        raise ValueError(f"{where}: key 'dual' must be a table {{spacing, patch_width}}; "
                         f"got {dual!r}")
    out = []
    for y in _ys(w, where):
        if dual_tyres and dual is not None:
            if set(dual) - {"spacing", "patch_width"}:
                raise ValueError(f"{where}: dual: unknown key(s) "
                                 f"{sorted(set(dual) - {'spacing', 'patch_width'})}")
            s = check_positive(f"{where}: dual spacing", _num(dual, "spacing", where))
            wd = _num(dual, "patch_width", where, width)
            out += [WheelSpec(body, x, y + d, kt / 2, ct / 2, None, length, wd)
                    for d in (-s / 2, s / 2)]
        else:
            out.append(WheelSpec(body, x, y, kt, ct, None, length, width))
    return out


def _body(b: Mapping[str, Any], where: str) -> BodySpec:
    unknown = set(b) - {"name", "mass", "x", "pitch_inertia", "roll_inertia"}
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {sorted(unknown)}")
    return BodySpec(str(_get(b, "name", where)), _num(b, "mass", where),
                    _num(b, "x", where, 0.0), _num(b, "pitch_inertia", where, None),
                    _num(b, "roll_inertia", where, None))


def _hitch(h: Mapping[str, Any], where: str) -> HitchSpec:
    unknown = set(h) - {"a", "b", "x", "roll"}
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {sorted(unknown)}")
    roll = h.get("roll", True)
    if not isinstance(roll, bool):
        raise ValueError(f"{where}: key 'roll' must be true or false; got {roll!r}")
    return HitchSpec(str(_get(h, "a", where)), str(_get(h, "b", where)),
                     _num(h, "x", where), roll)


def _axle_group(grp: Mapping[str, Any], bodies: Sequence[BodySpec], where: str
                ) -> tuple[BodySpec, list[SpringSpec], list[HitchSpec]]:
    """Expand a walking-beam ``[[axle_group]]`` into its beam body, the beam's
    suspension springs and the pins of its axles (docs/vbi.md, "Axle groups")."""
    allowed = {"name", "body", "axles", "x", "y", "k", "c", "mass", "pitch_inertia",
               "roll_inertia"}
    unknown = set(grp) - allowed
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {sorted(unknown)}")
    axles = _get(grp, "axles", where)
    if not isinstance(axles, list) or len(axles) < 2:
        raise ValueError(f"{where}: key 'axles' must list the >= 2 axle bodies of the group "
                         f"(tandem, tridem); got {axles!r}")
    bymap = {b.name: b for b in bodies}
    for a in axles:
        if a not in bymap:
            raise ValueError(f"{where}: key 'axles' names unknown body {a!r}; bodies are "
                             f"{sorted(bymap)}")
    name, chassis = str(_get(grp, "name", where)), str(_get(grp, "body", where))
    x = _num(grp, "x", where, float(np.mean([bymap[a].x for a in axles])))
    beam = BodySpec(name, _num(grp, "mass", where), x, _num(grp, "pitch_inertia", where),
                    _num(grp, "roll_inertia", where, None))
    rolling = [a for a in axles if bymap[a].roll_inertia is not None]
    if rolling and (beam.roll_inertia is None or len(rolling) != len(axles)):
        raise ValueError(f"{where}: key 'roll_inertia' is needed (and every axle needs one) "
                         f"when axles of the group roll (axles with roll: {rolling})")
    k, c = _num(grp, "k", where), _num(grp, "c", where, 0.0)
    springs = [SpringSpec(chassis, name, x, y, k, c) for y in _ys(grp, where)]
    pins = [HitchSpec(name, a, bymap[a].x, roll=beam.roll_inertia is not None)
            for a in axles]
    return beam, springs, pins


def from_dict(data: Mapping[str, Any], source: str = "vehicle", *,
              dual_tyres: bool = False) -> Vehicle:
    """Build a vehicle from a dict in the TOML vehicle format (docs/vbi.md).

    Parameters
    ----------
    data : mapping
        Parsed TOML (keys ``name``, ``body``, ``spring``, ``wheel``).
    source : str
        Used in error messages (file name).
    dual_tyres : bool
        Split every wheel that has a ``dual`` table into its two tyres (each with
        half the tyre stiffness and damping, on its own lateral line); a vehicle
        without ``dual`` data is a ``ValueError``.
    """
    if not isinstance(dual_tyres, (bool, np.bool_)):
        raise ValueError(f"dual_tyres must be True or False; got {dual_tyres!r}")
    known = {"name", "description", "body", "spring", "wheel", "hitch", "axle_group",
             "source"}
    extra = set(data) - known
    if extra:
        raise ValueError(f"{source}: unknown key(s) {sorted(extra)}; allowed {sorted(known)}")
    bodies = [_body(b, f"{source}: body[{i}]") for i, b in enumerate(data.get("body", []))]
    springs = []
    for i, s in enumerate(data.get("spring", [])):
        where = f"{source}: spring[{i}]"
        unknown = set(s) - {"a", "b", "x", "y", "k", "c"}
        if unknown:
            raise ValueError(f"{where}: unknown key(s) {sorted(unknown)}")
        for y in _ys(s, where):
            springs.append(SpringSpec(str(_get(s, "a", where)), str(_get(s, "b", where)),
                                      _num(s, "x", where, 0.0), y, _num(s, "k", where),
                                      _num(s, "c", where, 0.0)))
    hitches = [_hitch(h, f"{source}: hitch[{i}]") for i, h in enumerate(data.get("hitch", []))]
    for i, grp in enumerate(data.get("axle_group", [])):
        beam, sp, hs = _axle_group(grp, bodies, f"{source}: axle_group[{i}]")
        bodies.append(beam)
        springs += sp
        hitches += hs
    wheels = []
    tables = _get(data, "wheel", source)
    if dual_tyres and not any("dual" in w for w in tables):
        raise ValueError(f"{source}: dual_tyres=True but no [[wheel]] has a 'dual' table")
    forces = []
    for i, w in enumerate(tables):
        new = _wheel_specs(w, f"{source}: wheel[{i}]", dual_tyres)
        wheels += new
        if "force" in w:
            forces += [_num(w, "force", f"{source}: wheel[{i}]")] * len(new)
    if forces and (bodies or len(forces) != len(wheels)):
        raise ValueError(f"{source}: key 'force' is for vehicles without [[body]] (moving "
                         "forces), and then every [[wheel]] needs one")
    name = str(data.get("name", source)) + (" (dual tyres)" if dual_tyres else "")
    spec = VehicleSpec(name=name, bodies=tuple(bodies),
                       springs=tuple(springs), wheels=tuple(wheels),
                       forces=tuple(forces) if forces else None,
                       description=str(data.get("description", "")), hitches=tuple(hitches))
    return build(spec)


def load(name_or_path: str | Path, *, dual_tyres: bool = False) -> Vehicle:
    """Load a vehicle: a name from :func:`available` or a path to a TOML file
    (``dual_tyres``: see :func:`from_dict`).

    A relative path is taken from the working directory (scenario and study
    files resolve their ``file`` keys against their own folder first).

    Raises
    ------
    ValueError
        A ``.toml`` path that does not exist ("not found"), malformed TOML, an
        invalid vehicle, or a name that is neither a shipped vehicle nor a path.
    """
    p = Path(name_or_path)
    if p.suffix.lower() == ".toml":
        if not p.is_file():
            raise ValueError(f"vehicle file {str(p)!r} not found")
        with open(p, "rb") as fh:
            try:
                data = tomllib.load(fh)
            except tomllib.TOMLDecodeError as e:
                raise ValueError(f"{p}: malformed TOML: {e}") from None
            except UnicodeDecodeError as e:
                raise ValueError(f"{p}: not a TOML text file (not UTF-8: byte {e.start})"
                                 ) from None
        return from_dict(data, str(p), dual_tyres=dual_tyres)
    names = available()
    key = str(name_or_path).replace("-", "_").lower()
    if key not in names:
        raise ValueError(f"vehicle must be one of {names} or a path to a .toml file; "
                         f"got {name_or_path!r}")
    text = resources.files("vbi_backends.vehicles").joinpath("data", f"{key}.toml").read_bytes()
    return from_dict(tomllib.loads(text.decode()), f"{key}.toml", dual_tyres=dual_tyres)


def h20_44(*, dual_tyres: bool = False) -> Vehicle:
    """The AASHTO H20-44 truck of the seed paper (Table 1): 3D, 7 DOF, 4 wheels.

    DOFs: ``body.bounce``, ``body.pitch``, ``body.roll``, ``front_axle.bounce``,
    ``front_axle.roll``, ``rear_axle.bounce``, ``rear_axle.roll``. Wheels: front
    left, front right (x = 0), rear left, rear right (x = -4.27 m), y = +-0.915 m.
    Body centre of mass 3.48633 m behind the front axle (20 / 80 % static
    axle-load split). Total mass 18600 kg.

    The seed's masses make it 2.6 % HEAVIER than AASHTO's H20: axle loads 36.5 / 146.0
    kN (182.5 kN at g = 9.81) against the code's 8 / 32 kip = 35.6 / 142.3 kN (177.9
    kN). The split (20 / 80 %) and the geometry are AASHTO's; the weight is the seed's
    Table 1. Scale the responses by 177.9 / 182.5 = 0.975 to quote an AASHTO H20.

    Tyre contact patches (used with ``Scenario(tyre_patch="vehicle")``): 0.254 m
    long; 0.254 m wide at the front, 0.508 m at the rear (the AASHTO LRFD
    3.6.1.2.5 rectangle of a wheel of one or two tyres). ``dual_tyres=True``: the
    rear wheels become dual tyres (two tyres 0.3048 m apart, each 0.2032 m wide,
    half the wheel's kt and ct each, on their own road lines): 6 contact points.
    Sources and assumptions: the data file ``h20_44.toml``.
    """
    return load("h20_44", dual_tyres=dual_tyres)


def hs20_44(rear_spacing: float = 4.27, *, dual_tyres: bool = False) -> Vehicle:
    """The AASHTO HS20-44 tractor-semitrailer (8/32/32 kip), 3D, 10 DOF, 6 wheels.

    Tractor body (bounce, pitch, roll) and semitrailer body (pitch; its bounce and
    roll follow the roll-rigid fifth wheel over the drive axle, x = -4.27 m), three
    axles (bounce, roll). ``rear_spacing`` (m, AASHTO's V, in [4.27, 9.14]): the
    drive-to-trailer axle spacing; the semitrailer is stretched about the hitch (its
    centre of mass and axle move in proportion, so the static axle loads stay
    8/32/32 kip; its pitch inertia scales with the square of the stretch, i.e. the
    same relative radius of gyration). Sources and assumptions: ``hs20_44.toml``.
    """
    rear_spacing = check_range("rear_spacing (m, AASHTO HS20-44 V = 14 to 30 ft)",
                               rear_spacing, 4.27, 9.14, atol=1e-9)
    veh = load("hs20_44", dual_tyres=dual_tyres)
    if rear_spacing == 4.27:
        return veh
    spec = veh.spec
    xh, ratio = spec.hitches[0].x, rear_spacing / 4.27

    def move(x: float) -> float:
        return xh + (x - xh) * ratio if x < xh - 1e-9 else x

    bodies = tuple(replace(b, x=move(b.x), pitch_inertia=b.pitch_inertia * ratio**2)
                   if b.name == "trailer" else replace(b, x=move(b.x)) for b in spec.bodies)
    new = replace(spec, name=f"{spec.name} (V = {rear_spacing:g} m)", bodies=bodies,
                  springs=tuple(replace(s, x=move(s.x)) for s in spec.springs),
                  wheels=tuple(replace(w, x=move(w.x)) for w in spec.wheels))
    return build(new)


def moving_force(P: float | Sequence[float], *, axle_x: float | Sequence[float] = 0.0
                 ) -> Vehicle:
    """Moving constant vertical force(s): a vehicle with no DOFs.

    Parameters
    ----------
    P : float or sequence of float
        Downward force of each axle, N, > 0.
    axle_x : float or sequence of float
        Axle positions, m, from the front axle (0) backwards (<= 0), same length as ``P``.
    """
    Ps = np.atleast_1d(check_finite_array("P", P))
    xs = np.atleast_1d(check_finite_array("axle_x", axle_x))
    if xs.shape != Ps.shape:
        raise ValueError(f"axle_x must have one entry per force; got {xs.shape} for P "
                         f"{Ps.shape}")
    for p in Ps:
        check_positive("P", p)
    wheels = tuple(WheelSpec("", float(x), 0.0, np.inf, 0.0) for x in xs)
    spec = VehicleSpec(name="moving force", bodies=(), springs=(), wheels=wheels,
                       forces=tuple(float(p) for p in Ps), description="moving constant forces")
    return build(spec)


def sprung_mass(*, m: float = 5750.0, k: float = 1.595e6, c: float = 0.0) -> Vehicle:
    """A single mass ``m`` (kg) on one spring ``k`` (N/m) and dashpot ``c`` (N s/m) that
    is the tyre (unilateral contact). DOF ``body.bounce``. Defaults: the Yang & Yau (1997)
    benchmark (5750 kg, 1595 kN/m, undamped); point contact (no tyre patch: the
    benchmark's)."""
    spec = VehicleSpec(
        name="sprung mass",
        bodies=(BodySpec("body", check_positive("m", m), 0.0),),
        springs=(),
        wheels=(WheelSpec("body", 0.0, 0.0, check_positive("k", k),
                          check_positive("c", c, allow_zero=True)),),
        description=f"sprung mass m={m} kg, k={k} N/m, c={c} N s/m",
    )
    return build(spec)


def quarter_car(*, ms: float = 250.0, mu: float = 37.5, ks: float = 15825.0, cs: float = 1500.0,
                kt: float = 163250.0, ct: float = 0.0, patch_length: float = 0.25) -> Vehicle:
    """Quarter car: sprung mass ``ms`` on suspension ``(ks, cs)`` over an unsprung mass
    ``mu`` on a tyre ``(kt, ct)`` (kg, N/m, N s/m). DOFs ``body.bounce``, ``axle.bounce``.
    Defaults: the IRI Golden Car scaled to a 250 kg sprung mass; tyre patch
    ``patch_length`` (m, used with ``Scenario(tyre_patch="vehicle")``) 0.25 m: the
    250 mm moving average by which ASTM E1926 (the IRI) represents the tyre
    envelopment; no width (a quarter car has no lateral extent)."""
    spec = VehicleSpec(
        name="quarter car",
        bodies=(BodySpec("body", check_positive("ms", ms)),
                BodySpec("axle", check_positive("mu", mu))),
        springs=(SpringSpec("body", "axle", 0.0, 0.0, check_positive("ks", ks),
                            check_positive("cs", cs, allow_zero=True)),),
        wheels=(WheelSpec("axle", 0.0, 0.0, check_positive("kt", kt),
                          check_positive("ct", ct, allow_zero=True),
                          patch_length=check_positive("patch_length", patch_length,
                                                      allow_zero=True)),),
        description="quarter car",
    )
    return build(spec)


def half_car(*, body_mass: float = 17000.0, pitch_inertia: float = 9.0e4,
             axle_spacing: float = 4.27, body_x: float = -3.4863294117647055,
             front_axle_mass: float = 600.0, rear_axle_mass: float = 1000.0,
             ks_front: float = 2.32e5, ks_rear: float = 7.46e5,
             cs_front: float = 5.0e4, cs_rear: float = 7.0e4,
             kt_front: float = 1.57e6, kt_rear: float = 3.14e6,
             ct_front: float = 200.0, ct_rear: float = 400.0,
             patch_length: float = 0.254) -> Vehicle:
    """Pitch-plane two-axle vehicle (4 DOF: body bounce and pitch, axle bounces).

    Front axle at x = 0, rear axle at ``-axle_spacing``, body centre of mass at
    ``body_x`` (m, negative = behind the front axle). Masses kg, inertia kg m^2,
    stiffnesses N/m, dampings N s/m, per axle (both sides together). Defaults:
    the H20-44 values lumped per axle (equal to ``h20_44().planar()``), tyre patch
    length 0.254 m (the H20-44's; no width: the lumped wheel reads the lane centre).
    """
    s = check_positive("axle_spacing", axle_spacing)
    if not -s <= body_x <= 0:
        raise ValueError(f"body_x must lie between the axles, in [{-s}, 0] m; got {body_x}")
    spec = VehicleSpec(
        name="half car",
        bodies=(BodySpec("body", check_positive("body_mass", body_mass), float(body_x),
                         pitch_inertia=check_positive("pitch_inertia", pitch_inertia)),
                BodySpec("front_axle", check_positive("front_axle_mass", front_axle_mass), 0.0),
                BodySpec("rear_axle", check_positive("rear_axle_mass", rear_axle_mass), -s)),
        springs=(SpringSpec("body", "front_axle", 0.0, 0.0, ks_front, cs_front),
                 SpringSpec("body", "rear_axle", -s, 0.0, ks_rear, cs_rear)),
        wheels=(WheelSpec("front_axle", 0.0, 0.0, kt_front, ct_front,
                          patch_length=check_positive("patch_length", patch_length,
                                                      allow_zero=True)),
                WheelSpec("rear_axle", -s, 0.0, kt_rear, ct_rear, patch_length=patch_length)),
        description="pitch-plane two-axle vehicle",
    )
    return build(spec)
