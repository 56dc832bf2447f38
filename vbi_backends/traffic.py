"""Random traffic: vehicle types, gross weights and gaps drawn per Monte Carlo sample.

A traffic table (the ``[traffic]`` table of a study file, or :meth:`Traffic.from_dict`)::

    [traffic]
    count = 3                  # vehicles per sample: a platoon in one lane
    gap = { distribution = "lognormal", mean = 30.0, cov = 0.4 }   # m, see below
    lane_offset = 0.0          # m, the platoon's lane
    [[traffic.types]]
    vehicle = "tractor_3s2"    # a library vehicle, a factory name or a *.toml file
    probability = 0.7
    gross_weight = { distribution = "normal", mean = 300e3, cov = 0.15 }   # N
    [[traffic.types]]
    vehicle = "h20_44"
    probability = 0.3          # omitted gross_weight: the vehicle as built

or, instead of ``types`` and ``gap``, ``wim = "wim.csv"``: a user WIM-like table with
the columns ``type`` (a vehicle name as above), ``gross_weight`` (N) and ``spacing``
(m, the gap to the vehicle ahead); each vehicle of a sample is one row drawn uniformly
with replacement (a bootstrap of the recorded traffic).

Draws (:meth:`Traffic.draw`): vehicle ``k`` of sample ``i`` has its type drawn with
the table's probabilities, its gross weight from its type's distribution and the gap
ahead of it from ``gap``, all from ``numpy.random.default_rng(SeedSequence(seed,
spawn_key=(i, TRAFFIC_STREAM)))``: the same sample always gives the same traffic, a
stream independent of the sample's road (``spawn_key=(i,)``, the study convention).

Distributions (a table with ``distribution``): ``constant`` (``value``), ``normal``
(``mean`` and ``std`` or ``cov``; values <= 0 are redrawn: a normal truncated at 0),
``lognormal`` (``mean``, ``cov``: the lognormal with that mean and coefficient of
variation), ``uniform`` (``low``, ``high``), ``exponential`` (``mean``; for gaps:
the headway of Poisson arrivals at constant speed).

Gross weight scaling (:func:`scale_vehicle`): a drawn gross weight ``W`` scales the
vehicle by ``r = W / (m g)`` (``m`` its mass, ``g = 9.81 m/s^2``): every mass and
inertia, suspension and tyre stiffness and damping (and a moving force) times ``r``.
The scaled vehicle has the same natural frequencies, damping ratios and static
deflections, and ``r`` times the static wheel loads: a heavier copy of the same
truck (the field's simplest rule; a real payload changes mostly the trailer's mass).
"""

from __future__ import annotations

import csv
import dataclasses
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import builders
from .vehicles.model import Vehicle, build

__all__ = ["TRAFFIC_STREAM", "Distribution", "Traffic", "TrafficVehicle", "platoon",
           "scale_vehicle", "vehicle_table"]

#: Second spawn-key entry of the traffic stream of a sample: ``(sample, TRAFFIC_STREAM)``.
TRAFFIC_STREAM = 1
GRAVITY = 9.81

_DISTRIBUTIONS = {"constant": ("value",), "normal": ("mean", "std", "cov"),
                  "lognormal": ("mean", "cov"), "uniform": ("low", "high"),
                  "exponential": ("mean",)}


def _number(where: str, table: Mapping[str, Any], key: str, positive: bool = True) -> float:
    v = table.get(key)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ValueError(f"{where} {key} must be a finite number; got {v!r}")
    if positive and v <= 0:
        raise ValueError(f"{where} {key} must be > 0; got {v!r}")
    return float(v)


@dataclass(frozen=True)
class Distribution:
    """A positive random quantity (see the module docstring for the kinds).

    Attributes
    ----------
    kind : str
        ``constant``, ``normal``, ``lognormal``, ``uniform`` or ``exponential``.
    params : tuple of (str, float)
        Its parameters, in the table's units.
    """

    kind: str
    params: tuple[tuple[str, float], ...]

    @classmethod
    def from_dict(cls, table: Any, where: str) -> Distribution:
        """Parse ``{distribution = ..., <parameters>}``; ``ValueError`` naming the key."""
        if not isinstance(table, Mapping):
            raise ValueError(f"{where} must be a table with a 'distribution'; got {table!r}")
        kind = table.get("distribution")
        if kind not in _DISTRIBUTIONS:
            raise ValueError(f"{where} distribution must be one of "
                             f"{', '.join(map(repr, _DISTRIBUTIONS))}; got {kind!r}")
        allowed = _DISTRIBUTIONS[kind]
        extra = set(table) - {"distribution", *allowed}
        if extra:
            raise ValueError(f"{where}: unknown key(s) {sorted(extra)} for {kind!r}; allowed "
                             f"{list(allowed)}")
        if kind == "normal":
            if ("std" in table) == ("cov" in table):
                raise ValueError(f"{where}: a normal needs exactly one of 'std' or 'cov'")
            mean = _number(where, table, "mean")
            std = (_number(where, table, "std") if "std" in table
                   else mean * _number(where, table, "cov"))
            return cls(kind, (("mean", mean), ("std", std)))
        vals = tuple((k, _number(where, table, k)) for k in allowed)
        if kind == "uniform" and vals[1][1] <= vals[0][1]:
            raise ValueError(f"{where} high must be > low; got {dict(vals)}")
        return cls(kind, vals)

    @property
    def mean(self) -> float:
        """The distribution's mean (the truncated normal's is that of the untruncated one
        when ``std << mean``; exact for the others)."""
        p = dict(self.params)
        if self.kind == "constant":
            return p["value"]
        if self.kind == "uniform":
            return 0.5 * (p["low"] + p["high"])
        return p["mean"]

    def sample(self, rng: np.random.Generator) -> float:
        """One draw (> 0)."""
        p = dict(self.params)
        if self.kind == "constant":
            return p["value"]
        if self.kind == "uniform":
            return float(rng.uniform(p["low"], p["high"]))
        if self.kind == "exponential":
            return float(rng.exponential(p["mean"]))
        if self.kind == "lognormal":
            s2 = math.log1p(p["cov"] ** 2)
            return float(rng.lognormal(math.log(p["mean"]) - 0.5 * s2, math.sqrt(s2)))
        for _ in range(1000):          # normal truncated at 0 by rejection
            x = float(rng.normal(p["mean"], p["std"]))
            if x > 0:
                return x
        raise ValueError(f"normal(mean={p['mean']:g}, std={p['std']:g}) is almost never > 0")


@dataclass(frozen=True)
class TrafficVehicle:
    """One drawn vehicle: ``vehicle`` (name), ``gross_weight`` (N, None = as built) and
    ``gap`` (m, clear distance to the vehicle ahead; 0 for the leader)."""

    vehicle: str
    gross_weight: float | None
    gap: float


@dataclass(frozen=True)
class Traffic:
    """A random traffic model (see the module docstring).

    Attributes
    ----------
    count : int
        Vehicles per sample.
    vehicles : tuple of str
        Vehicle names of the types (or of the WIM rows).
    probabilities : tuple of float
        Type probabilities (sum 1; WIM: ``1 / n_rows`` each).
    weights : tuple of (Distribution or None)
        Gross weight distribution per type, N (WIM: the row's weight, constant).
    gap : Distribution or None
        Gap distribution, m (None with a WIM table: the rows' spacing).
    gaps : tuple of float
        The WIM rows' spacings, m (empty without a WIM table).
    lane_offset : float
        Lane of the platoon, m.
    """

    count: int
    vehicles: tuple[str, ...]
    probabilities: tuple[float, ...]
    weights: tuple[Distribution | None, ...]
    gap: Distribution | None
    gaps: tuple[float, ...] = ()
    lane_offset: float = 0.0

    @classmethod
    def from_dict(cls, table: Mapping[str, Any],
                  base_dir: str | os.PathLike[str] | None = None,
                  where: str = "[traffic]") -> Traffic:
        """Parse a ``[traffic]`` table (``wim`` resolves against ``base_dir``).

        Raises
        ------
        ValueError
            Unknown key, probabilities that are negative or do not sum to 1 (within
            1e-9), a bad distribution, a bad WIM file; naming the key.
        """
        if not isinstance(table, Mapping):
            raise ValueError(f"{where} must be a table; got {table!r}")
        extra = set(table) - {"count", "gap", "types", "wim", "lane_offset"}
        if extra:
            raise ValueError(f"{where}: unknown key(s) {sorted(extra)}; allowed 'count', "
                             "'gap', 'types', 'wim', 'lane_offset'")
        count = table.get("count", 1)
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            raise ValueError(f"{where} count must be an integer >= 1; got {count!r}")
        lane = float(_number(where, {"lane_offset": table.get("lane_offset", 0.0)},
                             "lane_offset", positive=False))
        if ("wim" in table) == ("types" in table):
            raise ValueError(f"{where}: give exactly one of 'types' (with 'gap') or 'wim' "
                             "(a CSV: type, gross_weight, spacing)")
        if "wim" in table:
            if "gap" in table:
                raise ValueError(f"{where} gap: a WIM table brings its own spacings")
            path = builders.resolve_path(table["wim"], base_dir, f"{where} wim")
            names, weights, gaps = _read_wim(path, f"{where} wim")
            n = len(names)
            out = cls(count, tuple(names), (1.0 / n,) * n,
                      tuple(Distribution("constant", (("value", w),)) for w in weights),
                      None, tuple(gaps), lane)
            _check_names(out, f"{where} wim")
            return out
        types = table["types"]
        if not isinstance(types, list) or not types or not all(isinstance(t, Mapping)
                                                               for t in types):
            raise ValueError(f"{where} types must be a non-empty array of tables "
                             f"([[traffic.types]]); got {types!r}")
        names, probs, weights = [], [], []
        for i, t in enumerate(types):
            w = f"{where} types[{i}]"
            extra = set(t) - {"vehicle", "probability", "gross_weight"}
            if extra:
                raise ValueError(f"{w}: unknown key(s) {sorted(extra)}")
            if not isinstance(t.get("vehicle"), str):
                raise ValueError(f"{w} vehicle (a vehicle name) is required")
            names.append(t["vehicle"])
            probs.append(_number(w, t, "probability", positive=False))
            if probs[-1] < 0:
                raise ValueError(f"{w} probability must be >= 0; got {probs[-1]!r}")
            weights.append(Distribution.from_dict(t["gross_weight"], f"{w} gross_weight")
                           if "gross_weight" in t else None)
        if not math.isclose(sum(probs), 1.0, abs_tol=1e-9):
            raise ValueError(f"{where} types: the probabilities must sum to 1; got "
                             f"{sum(probs)!r}")
        if "gap" not in table:
            raise ValueError(f"{where} gap (a distribution of the gaps, m) is required")
        gap = Distribution.from_dict(table["gap"], f"{where} gap")
        out = cls(count, tuple(names), tuple(probs), tuple(weights), gap, (), lane)
        _check_names(out, f"{where} types")
        return out

    def rng(self, seed: int, sample: int) -> np.random.Generator:
        """The traffic stream of ``sample``: ``SeedSequence(seed, spawn_key=(sample,
        TRAFFIC_STREAM))`` (independent of the sample's road, ``spawn_key=(sample,)``)."""
        return np.random.default_rng(np.random.SeedSequence(
            seed, spawn_key=(int(sample), TRAFFIC_STREAM)))

    def draw(self, seed: int, sample: int) -> list[TrafficVehicle]:
        """The ``count`` vehicles of ``sample``, leader first (same sample, same traffic)."""
        rng = self.rng(seed, sample)
        out = []
        for k in range(self.count):
            j = int(rng.choice(len(self.vehicles), p=np.asarray(self.probabilities)))
            dist = self.weights[j]
            weight = None if dist is None else dist.sample(rng)
            if k == 0:
                gap = 0.0
            elif self.gap is None:
                gap = self.gaps[j]
            else:
                gap = self.gap.sample(rng)
            out.append(TrafficVehicle(self.vehicles[j], weight, gap))
        return out


def _read_wim(path: Path, where: str) -> tuple[list[str], list[float], list[float]]:
    """Rows ``type, gross_weight, spacing`` of a WIM-like CSV (N, m; > 0)."""
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        cols = {"type", "gross_weight", "spacing"}
        if reader.fieldnames is None or not cols <= set(reader.fieldnames):
            raise ValueError(f"{where} {str(path)!r} must have the columns type, "
                             f"gross_weight (N), spacing (m); got {reader.fieldnames}")
        names, weights, gaps = [], [], []
        for i, row in enumerate(reader):
            try:
                w, s = float(row["gross_weight"]), float(row["spacing"])
            except ValueError:
                raise ValueError(f"{where} row {i + 1}: gross_weight and spacing must be "
                                 f"numbers; got {row}") from None
            if not (w > 0 and s >= 0 and math.isfinite(w) and math.isfinite(s)):
                raise ValueError(f"{where} row {i + 1}: gross_weight must be > 0 N and "
                                 f"spacing >= 0 m; got {row}")
            names.append(row["type"].strip())
            weights.append(w)
            gaps.append(s)
    if not names:
        raise ValueError(f"{where} {str(path)!r} has no rows")
    return names, weights, gaps


def scale_vehicle(vehicle: Vehicle, gross_weight: float, gravity: float = GRAVITY) -> Vehicle:
    """``vehicle`` scaled to ``gross_weight`` (N): see the module docstring's rule.

    Every mass and inertia, suspension and tyre stiffness and damping (and the forces of a
    moving-force vehicle) times ``r = gross_weight / (mass * gravity)`` (for a moving
    force, ``r = gross_weight / sum(forces)``): same frequencies and static deflections,
    ``r`` times the wheel loads.

    Raises
    ------
    ValueError
        A gross weight that is not finite and > 0.
    """
    if not (isinstance(gross_weight, (int, float)) and math.isfinite(gross_weight)
            and gross_weight > 0):
        raise ValueError(f"gross_weight must be a finite weight > 0 N; got {gross_weight!r}")
    spec = vehicle.spec
    if vehicle.is_force:
        r = gross_weight / float(np.sum(vehicle.static_wheel_loads()))
    else:
        r = gross_weight / (vehicle.mass * gravity)

    def times(x: float | None) -> float | None:
        return None if x is None else r * x

    bodies = tuple(dataclasses.replace(b, mass=r * b.mass, pitch_inertia=times(b.pitch_inertia),
                                       roll_inertia=times(b.roll_inertia)) for b in spec.bodies)
    springs = tuple(dataclasses.replace(s, k=r * s.k, c=r * s.c) for s in spec.springs)
    wheels = tuple(dataclasses.replace(w, kt=r * w.kt, ct=r * w.ct,
                                       tyre_kt=None if w.tyre_kt is None
                                       else tuple(r * k for k in w.tyre_kt))
                   for w in spec.wheels)
    forces = None if spec.forces is None else tuple(r * f for f in spec.forces)
    return build(dataclasses.replace(spec, name=f"{spec.name} at {gross_weight / 1e3:g} kN",
                                     bodies=bodies, springs=springs, wheels=wheels,
                                     forces=forces))


def vehicle_table(name: str) -> dict[str, Any]:
    """The vehicle table of a vehicle name (a ``*.toml`` file, a factory, a library name)."""
    from .vehicles import library

    if name.endswith(".toml"):
        return {"file": name}
    if name in builders.VEHICLE_TYPES and name not in ("load", "moving_force"):
        return {"type": name}
    if name in library.available():
        return {"type": "load", "name_or_path": name}
    raise ValueError(f"unknown vehicle {name!r}; allowed: a library vehicle ("
                     + ", ".join(map(repr, library.available())) + ") or a *.toml file")


def _check_names(traffic: Traffic, where: str) -> None:
    for n in traffic.vehicles:
        try:
            vehicle_table(n)
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None


def platoon(traffic: Traffic, seed: int, sample: int,
            base_dir: str | os.PathLike[str] | None = None
            ) -> list[tuple[Vehicle, float]]:
    """The vehicles of ``sample`` as ``(vehicle, start)``: the LAST vehicle's rearmost wheel
    at road ``x = 0``, every vehicle ahead at ``start_k = start_{k+1} + length_{k+1} +
    gap_{k+1}`` (m): a platoon in one lane (all at one speed, the gaps stay constant)."""
    drawn = traffic.draw(seed, sample)
    built = []
    for i, d in enumerate(drawn):
        veh = builders.build_vehicle(vehicle_table(d.vehicle), base_dir, f"traffic[{i}]")
        built.append(veh if d.gross_weight is None else scale_vehicle(veh, d.gross_weight))
    starts = [0.0] * len(built)
    for k in range(len(built) - 2, -1, -1):
        starts[k] = starts[k + 1] + built[k + 1].length + drawn[k + 1].gap
    return list(zip(built, starts))
