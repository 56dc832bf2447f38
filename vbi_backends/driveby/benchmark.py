"""The drive-by benchmark behind ``vbi driveby``: a study with a ``[driveby]`` table.

A drive-by benchmark file is a study file (``docs/studies.md``: ``[study]``, ``[grid]``,
``[road]``, ``[bridge]``, ``[vehicle]``, ...) plus a ``[driveby]`` table::

    [driveby]
    classes = ["smooth", "A", "B"]            # ISO 8608 classes (override [road] class);
                                              # "smooth": no roughness (the reference)
    band = [3.0, 7.0]                         # search band of the bridge peak, Hz
    highpass = 0.2                            # high-pass of the acceleration integration, Hz
    [[driveby.damage]]                        # damage states (vbi_backends.damage.apply)
    case = "healthy"
    [[driveby.damage]]
    case = "girder_segment"
    alpha = 0.3
    index = 0
    x = [8.0, 17.0]
    label = "g0-seg-30"                       # optional column label
    [driveby.sensor]                          # vbi_backends.driveby.Accelerometer
    noise_density = 0.001
    sampling_rate = 200.0

It runs through the study runner (:func:`vbi_backends.study.run_study`: resumable,
committed task by task, the same table whatever the number of workers): the grid
``samples x speeds x descriptions x backends (x vehicles x lanes)`` makes the tasks, and
each task (:func:`driveby_task`) runs its crossing once per roughness class and damage
state, on the SAME random road (the class only scales it: same seed, same spectral
slope) and with the SAME sensor noise (:func:`~vbi_backends.driveby.sensors.sensor_seed`
of the task's sample), so every comparison between classes, damage states, speeds and
descriptions is paired. Crossings = tasks x classes x damage states.

Features of one crossing (:func:`crossing_features`), per wheel ``<w>`` (``a0L`` = first
axle, left wheel; ``R`` right; ``C`` a single wheel):

* ``f_exact_<w>``: identified bridge frequency (Hz), spectral peak in ``band`` of the
  exact contact-point response while the wheel is on the deck;
* ``f_sensor_<w>``: the same from the contact point rebuilt from the recorded (noisy,
  sampled, filtered, quantised) accelerations of every vehicle DOF, its on-deck window
  placed with the position-tag error;
* ``rms_sensor_<w>``: rms (m) of that rebuilt response band-passed to ``band`` on the deck;
* ``f_residual_<side>``: peak of the two-axle residual of a wheel track (Yang-type
  indicator: the road cancels), ``side`` = ``L``/``R``/``C``;
* ``f_lr_a<i>``, ``rms_lr_a<i>``: peak and band rms of the left-right difference of axle i;
* ``f_true``: the first natural frequency of the (damaged) bridge, Hz;
* ``sig_<w>_<k>``: the rebuilt contact point (m) band-passed to 0.5-20 Hz at
  :data:`SIGNAL_POINTS` equally spaced positions of the wheel on the deck (the
  dataset's ``signals`` array).

The dataset (:func:`write_dataset`) has one row per crossing with the labels ``sample,
speed, description, backend, [vehicle, lane,] road_class, damage`` and these features,
plus ``di_sensor_<w> = f_healthy - f_sensor_<w>`` (the damage index, Hz; ``f_healthy``
the healthy bridge's first frequency).
"""

from __future__ import annotations

import dataclasses
import inspect
import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from .. import damage as damage_mod
from ..result import Result
from . import signals as sg
from .identify import peak_frequency
from .sensors import Accelerometer, sensor_seed

__all__ = ["SMOOTH", "TASK_FUNCTION", "DrivebyConfig", "crossing_features", "driveby_study",
           "driveby_task", "parse_config", "wheel_names"]

TASK_FUNCTION = "vbi_backends.driveby.benchmark:driveby_task"
#: The roughness "class" of a smooth road (no profile: the bridge-only reference).
SMOOTH = "smooth"
_KEYS = ("classes", "damage", "sensor", "band", "highpass")
_DAMAGED: dict[tuple[str, str], Any] = {}
_DAMAGED_SIZE = 16


@dataclasses.dataclass(frozen=True)
class DrivebyConfig:
    """A validated ``[driveby]`` table (module docstring)."""

    classes: tuple[str, ...]
    damage: tuple[dict[str, Any], ...]
    labels: tuple[str, ...]
    sensor: dict[str, Any]
    band: tuple[float, float] | None
    highpass: float


def _label(case: Mapping[str, Any]) -> str:
    if "label" in case:
        return str(case["label"])
    if case.get("case", "healthy") == "healthy":
        return "healthy"
    parts = [str(case["case"])]
    for k in sorted(case):
        if k not in ("case", "label"):
            v = case[k]
            parts.append(f"{k}{'-'.join(f'{u:g}' for u in v) if isinstance(v, list) else v}")
    return "_".join(parts)


def _check_damage_keys(case: Mapping[str, Any]) -> None:
    """Refuse an unknown case name, an unknown or a missing keyword of a
    ``[[driveby.damage]]`` entry before any task runs (the keywords of its
    :data:`vbi_backends.damage.CASES` function)."""
    name = case.get("case")
    if name != "healthy" and name not in damage_mod.CASES:
        raise ValueError(f"[driveby] damage: case must be one of "
                         f"{['healthy', *damage_mod.CASES]}; got {name!r}")
    params = ({} if name == "healthy" else
              dict(list(inspect.signature(damage_mod.CASES[name]).parameters.items())[1:]))
    allowed = ["case", "label", *params]
    extra = sorted(set(case) - set(allowed))
    if extra:
        raise ValueError(f"[driveby] damage: unknown key(s) {extra} of case {name!r}; "
                         f"allowed: {allowed}")
    missing = [k for k, v in params.items() if v.default is inspect.Parameter.empty
               and k not in case]
    if missing:
        raise ValueError(f"[driveby] damage: case {name!r} needs the key(s) {missing}")


def parse_config(table: Mapping[str, Any] | None) -> DrivebyConfig:
    """Validate a ``[driveby]`` table.

    Raises
    ------
    ValueError
        Unknown keys, no healthy state first, duplicate labels, a bad band or class.
    """
    if table is not None and not isinstance(table, Mapping):
        raise ValueError(f"[driveby] must be a table; got {table!r}")
    t = dict(table or {})
    extra = sorted(set(t) - set(_KEYS))
    if extra:
        raise ValueError(f"[driveby]: unknown key(s) {extra}; allowed: {list(_KEYS)}")
    classes = tuple(str(c) for c in t.get("classes", ("A",)))
    for c in classes:
        if c != SMOOTH and (c not in "ABCDEFGH" or len(c) != 1):
            raise ValueError(f"[driveby] classes: {c!r} is not an ISO 8608 class A-H or "
                             f"{SMOOTH!r}")
    dmg = t.get("damage", ({"case": "healthy"},))
    if not isinstance(dmg, (list, tuple)) or not all(isinstance(d, Mapping) for d in dmg):
        raise ValueError(f"[driveby] damage must be an array of tables ([[driveby.damage]]); "
                         f"got {dmg!r}")
    dmg = [dict(d) for d in dmg]
    for d in dmg:
        _check_damage_keys(d)
    if not dmg or dmg[0].get("case") != "healthy":
        raise ValueError("[driveby] damage: the first state must be {case = 'healthy'} (the "
                         "reference of the damage index)")
    labels = tuple(_label(d) for d in dmg)
    if len(set(labels)) != len(labels):
        raise ValueError(f"[driveby] damage: labels must be unique; got {list(labels)}")
    band = t.get("band")
    if band is not None:
        try:
            lo, hi = (float(b) for b in band)
        except (TypeError, ValueError):
            raise ValueError(f"[driveby] band must be [low, high] Hz; got {band!r}") from None
        if not 0 < lo < hi:
            raise ValueError(f"[driveby] band must be [low, high] Hz, 0 < low < high; "
                             f"got {band!r}")
        band = (lo, hi)
    hp = float(t.get("highpass", 0.2))
    if not (math.isfinite(hp) and hp >= 0):
        raise ValueError(f"[driveby] highpass must be a frequency >= 0 Hz; got {hp!r}")
    sensor = dict(t.get("sensor", {}))
    Accelerometer.from_table(sensor)
    return DrivebyConfig(classes, tuple({k: v for k, v in d.items() if k != "label"}
                                        for d in dmg), labels, sensor, band, hp)


def driveby_study(data: Mapping[str, Any], *, source: str = "", base_dir: Any = None
                  ) -> tuple[Any, DrivebyConfig]:
    """The study of a drive-by benchmark file (parsed TOML) and its configuration: the
    ``[driveby]`` table becomes the options of the task function :func:`driveby_task`."""
    from ..study import Study

    d = {k: v for k, v in data.items() if k != "driveby"}
    if "task" in d:
        raise ValueError("a drive-by file sets its own [task] (the drive-by task function); "
                         "remove the [task] table")
    cfg = parse_config(data.get("driveby"))
    d["task"] = {"function": TASK_FUNCTION, "config": dict(data.get("driveby") or {})}
    return Study.from_dict(d, source=source, base_dir=base_dir), cfg


def _damaged(base: Any, base_print: str, case: dict[str, Any]) -> tuple[Any, float]:
    """The damaged bridge of ``case`` and its first natural frequency (Hz), cached per
    process by the content digest ``base_print`` of ``base`` and the case."""
    key = (base_print, json.dumps(case, sort_keys=True, default=str))
    if key not in _DAMAGED:
        br = damage_mod.apply(base, case)
        _DAMAGED[key] = (br, float(br.eigen(1)[0][0]))
        while len(_DAMAGED) > _DAMAGED_SIZE:
            _DAMAGED.pop(next(iter(_DAMAGED)))
    return _DAMAGED[key]


def wheel_names(res: Result) -> list[str]:
    """``a<axle><side>`` per wheel (``<pass>:`` first with several passes): axles
    numbered from the front, side ``L``/``R`` from the axle's centre, ``C`` alone."""
    out = [""] * res.n_wheels
    n_pass = int(res.wheel_pass.max()) + 1
    for p in range(n_pass):
        ws = np.flatnonzero(res.wheel_pass == p)
        xs = np.unique(np.round(res.wheel_x[0, ws], 9))[::-1]
        for w in ws:
            a = int(np.flatnonzero(np.isclose(xs, res.wheel_x[0, w], atol=1e-9))[0])
            axle = ws[np.isclose(res.wheel_x[0, ws], res.wheel_x[0, w], atol=1e-9)]
            yc = res.wheel_y[axle].mean()
            side = "C" if axle.size == 1 else ("L" if res.wheel_y[w] > yc else "R")
            out[w] = (f"{p}:" if n_pass > 1 else "") + f"a{a}{side}"
    return out


def _window(res: Result, w: int, ts: np.ndarray, dx: float) -> np.ndarray:
    """Sample-time mask of wheel ``w`` on the deck, as placed by a position tag ``dx`` off."""
    on = res.on_deck[:, w]
    t_on = res.t[on]
    v = np.abs(np.gradient(res.wheel_x[:, w], res.t)).mean()
    shift = dx / v if v > 0 else 0.0
    return (ts >= t_on[0] + shift) & (ts <= t_on[-1] + shift)


#: Points of the stored signals along the deck, and their band (Hz).
SIGNAL_POINTS = 128
SIGNAL_BAND = (0.5, 20.0)


def _signals(res: Result, cps: np.ndarray, ts: np.ndarray, names: list[str]
             ) -> dict[str, float]:
    """The rebuilt contact point of every wheel, band-passed to :data:`SIGNAL_BAND`,
    at :data:`SIGNAL_POINTS` equally spaced positions of the wheel on the deck (m), as
    ``sig_<w>_<k>`` values."""
    ds = float(ts[1] - ts[0])
    bp = sg.band_pass(cps, ds, SIGNAL_BAND)
    out: dict[str, float] = {}
    for w, name in enumerate(names):
        on = res.on_deck[:, w]
        xw = res.wheel_x[:, w]
        xi = np.linspace(xw[on][0], xw[on][-1], SIGNAL_POINTS)
        t_at = np.interp(xi, xw, res.t)
        vals = np.interp(t_at, ts, bp[:, w])
        out.update({f"sig_{name}_{k:03d}": float(v) for k, v in enumerate(vals)})
    return out


def crossing_features(res: Result, vehicles: Any, sensor: Accelerometer,
                      seed: np.random.SeedSequence, band: tuple[float, float],
                      highpass: float = 0.2) -> dict[str, float]:
    """The features of one crossing (module docstring).

    Parameters
    ----------
    res : Result
    vehicles : Vehicle or sequence of Vehicle
        The vehicles of the passes.
    sensor : Accelerometer
        One channel per vehicle DOF (its noise density applies to every channel).
    seed : SeedSequence
        The task's sample seed (the sensor stream is derived from it).
    band : (float, float)
        Search band of the bridge peak, Hz.
    highpass : float
        High-pass of the integration, Hz.
    """
    names = wheel_names(res)
    cp = res.contact_point_response(vehicles)
    ts, acc, dx = sensor.measure(res.t, res.vehicle_acceleration, sensor_seed(seed, 0))
    ds = 1.0 / sensor.sampling_rate
    cps = sg.contact_point_from_accelerations(res, vehicles, acceleration=acc, dt=ds,
                                           highpass=highpass)
    out: dict[str, float] = {}
    bps = sg.band_pass(cps, ds, band)             # column by column: each wheel's own bits
    for w, name in enumerate(names):
        on = res.on_deck[:, w] & np.isfinite(cp[:, w])
        out[f"f_exact_{name}"] = peak_frequency(cp[on, w], res.dt, band)
        m = _window(res, w, ts, dx)
        out[f"f_sensor_{name}"] = peak_frequency(cps[m, w], ds, band)
        out[f"rms_sensor_{name}"] = float(np.sqrt(np.mean(bps[m, w] ** 2)))
    out.update(_signals(res, cps, ts, names))
    cpt = np.stack([np.interp(res.t, ts, cps[:, w]) for w in range(res.n_wheels)], axis=1)
    for front, rear in sg.axle_pairs(res):
        r = sg.axle_residual(res, cpt, front, rear)
        m = res.on_deck[:, front] & np.isfinite(r)
        out[f"f_residual_{names[front][-1]}"] = (peak_frequency(r[m], res.dt, band)
                                                 if m.sum() > 8 else math.nan)
    pairs = sg.left_right_pairs(res)
    diff = sg.left_right_difference(cpt, pairs)
    bpd = sg.band_pass(diff, res.dt, band) if pairs else diff
    for i, (left, _) in enumerate(pairs):
        m = res.on_deck[:, left]
        tag = names[left][:-1]
        out[f"f_lr_{tag}"] = peak_frequency(diff[m, i], res.dt, band)
        out[f"rms_lr_{tag}"] = float(np.sqrt(np.mean(bpd[m, i] ** 2)))
    return out


def driveby_task(study: Any, task: Any, *, config: Mapping[str, Any]) -> dict[str, float]:
    """Task function of a drive-by benchmark (module docstring): the features of the
    task's crossing for every roughness class and damage state, named
    ``<feature>@<class>@<damage label>``."""
    import vbi_backends as vbi

    from ..study import simulation
    from ..study.plan import study_bridge

    cfg = parse_config(config)
    base = study_bridge(study)
    base_print = damage_mod.fingerprint(base)
    f_healthy = _damaged(base, base_print, cfg.damage[0])[1]       # the first state: healthy
    band = cfg.band or (0.6 * f_healthy, 1.4 * f_healthy)
    sensor = Accelerometer.from_table(cfg.sensor)
    seed = task.seed_sequence(study.seed)
    opts = study.backend_options.get(task.backend, {})
    backend = vbi.get_backend(task.backend)      # resolved once for the task's crossings
    studies, roads = [], []
    for cls in cfg.classes:
        road_table = {k: v for k, v in study.road.items() if k not in ("gd0", "w")}
        st = dataclasses.replace(study, road={**road_table,
                                              "class": "A" if cls == SMOOTH else cls})
        studies.append(st)
        roads.append(None if cls == SMOOTH else simulation.road_for(st, task, base))
    rough = [i for i, r in enumerate(roads) if r is not None]
    out: dict[str, float] = {}
    for case, label in zip(cfg.damage, cfg.labels):
        br, f_true = _damaged(base, base_print, case)
        scs = [simulation.scenario_for(st, task, r, bridge=br) for st, r in zip(studies, roads)]
        # the rough classes differ only in their road: one batch (one reduction, block
        # right-hand sides; equal to one-at-a-time runs to round-off)
        runs = dict(zip(rough, vbi.simulate_batch([scs[i] for i in rough], backend=backend,
                                                  **opts))) if rough else {}
        for i, sc in enumerate(scs):
            res = runs[i] if i in runs else vbi.simulate(sc, backend=backend, **opts)
            feats = crossing_features(res, [p.vehicle for p in sc.passes], sensor, seed, band,
                                      cfg.highpass)
            feats["f_true"] = f_true
            out.update({f"{k}@{cfg.classes[i]}@{label}": v for k, v in feats.items()})
    return out
