"""The seed paper's study reproduced through the study runner (``vbi_backends.study``).

Two preset bridges (:func:`vbi_backends.bridges.presets.girder_bridge`, a simply
supported 25 m four-girder bridge, and
:func:`~vbi_backends.bridges.presets.continuous_slab`, a 15 + 20 + 15 m slab), the
H20-44 truck, speeds 10-35 m/s, ISO 8608 classes A-C, the four road descriptions
(identical, independent, isotropic coherent closed form, full 2D surface) on
``coupled-fem`` and the same roads on ``modal``, ``planar`` and ``vertical``.
``modal`` runs with its default static correction, so its difference to ``coupled-fem``
is the (small) dynamic truncation error, not a fidelity gap; ``planar`` and ``vertical``
run the equivalent beam (a model difference).

Each (bridge, class) pair is one :class:`vbi_backends.study.Study`, run by
:func:`vbi_backends.study.run_study` on any ``concurrent.futures.Executor`` (a
local pool, or a Dask client's executor). The task function :func:`paper_task`
does what the runner's default simulation task does (same road pairing, same
metric names) with two additions: the bridge is a preset deck (the ``[bridge]``
table names it), and the body ROLL and PITCH acceleration RMS are recorded. The study files are
written as TOML next to the results, so ``vbi study <file>`` (with this
repository on ``PYTHONPATH``) reruns them, e.g. on a cluster.
"""

from __future__ import annotations

import functools
import json
import math
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np

from .harness import NotRun, fmt, md_table, require

#: The closed-form coherence models of the ``fit`` descriptions: the default (bessel, within
#: 0.0012 of the isotropic coherence) and a cruder one (exp-power, within 0.011).
CRUDE_FIT = "exp-power"
DESCRIPTIONS = ("identical", "independent", "isotropic", "surface", "fit", f"fit:{CRUDE_FIT}")
BACKENDS = ("coupled-fem", "modal", "planar", "vertical")
#: The tyre model of every comparison between descriptions (both sides read the road
#: through the H20-44's AASHTO patches; lines through the exact lateral transfer).
TYRE = "vehicle"
#: The tyre sub-grid: on these classes the study also runs point contact, as a paired
#: tyre dimension, on the backends of :data:`TYRE_BACKENDS` (run time: the full grid
#: with both tyres on four backends would double the study).
TYRE_CLASSES = ("C",)
TYRE_BACKENDS = ("coupled-fem", "modal")
BRIDGES = {"girder_bridge": "simply supported 25 m, 4 AASHTO IV girders",
           "continuous_slab": "3-span continuous slab 15 + 20 + 15 m"}
REFERENCE = "surface"   # the complete surface description: paired differences against it


@functools.lru_cache(maxsize=4)
def _preset(name: str) -> Any:
    """The preset deck (one object per process and name: a batch needs one bridge
    object; nothing modifies it)."""
    presets = require("vbi_backends.bridges.presets")
    return getattr(presets, name)()


def paper_task(study: Any, task: Any) -> dict[str, float]:
    """Study task: one H20-44 crossing of a preset deck on the task's random road.

    Built on public APIs only (so internal changes of the runner's default task do not
    break it), with the same pairing rule: the wheel tracks are
    ``roadsurf.tracks(ISO8608(class), wheel paths, length, dx, coherence=description,
    seed=task.seed_sequence(study.seed))``, the same for every speed and backend; with
    ``[scenario] tyre_patch = "vehicle"`` the ``"surface"`` road is
    ``roadsurf.surface_strip`` under the patches (its wheel-path rows are the
    ``"isotropic"`` tracks). The road lies in the runner's road frame
    (:func:`vbi_backends.study.plan.road_frame`: from ``x = -ROAD_LEAD`` to
    ``ROAD_RUN_OUT`` past the deck, the deck at ``[road] approach`` or
    ``APPROACH_BOUND``), so a sample's road does not depend on the speed list; each task
    starts its truck ``speed * t_settle`` before the deck (its own run-in rule,
    ``VehiclePass.start = approach - run_in(speed)``), so every speed runs in for the
    same time on the same road instead of crawling the unused approach.
    ``study.bridge`` is ``{"type": "preset", "name": <preset function>}``.

    The tasks of one cell (same speed and backend, other samples and descriptions) can
    run together through :func:`paper_cell` (``paper_task.run_cell``: the runner then
    advances their crossings as one batch, equal to one-at-a-time runs to round-off).

    Returns the runner's metric names (``daf_deflection``, ``daf_moment``,
    ``max_contact_force``, ``dlc``, ``liftoff_count``, ``body_acc_rms``,
    ``body_acc_rms_wk``) plus ``body_roll_acc_rms`` and ``body_pitch_acc_rms``
    (rad/s^2, NaN for reduced vehicles without that DOF).
    """
    return paper_cell(study, [task])[0]


def paper_cell(study: Any, tasks: list[Any]) -> list[dict[str, float]]:
    """:func:`paper_task` for the tasks of one study cell, their crossings advanced together
    (:meth:`vbi_backends.backends.base.Backend.simulate_batch`), metrics in task order."""
    import vbi_backends as vbi

    backends = {t.backend for t in tasks}
    if len(backends) != 1:
        raise ValueError(f"tasks of one cell must share the backend; got {sorted(backends)}")
    bridge = _preset(study.bridge["name"])
    vehicle = vbi.vehicles.h20_44()
    scs = [_paper_scenario(study, t, bridge, vehicle) for t in tasks]
    results = vbi.simulate_batch(scs, backend=tasks[0].backend,
                                 **study.backend_options.get(tasks[0].backend, {}))
    return [_paper_metrics(res) for res in results]


paper_task.run_cell = paper_cell  # type: ignore[attr-defined]


def _paper_scenario(study: Any, task: Any, bridge: Any, vehicle: Any) -> Any:
    """The scenario of one paper-study task (the road rule of :func:`paper_task`)."""
    import vbi_backends as vbi
    from vbi_backends.study.plan import APPROACH_BOUND, ROAD_LEAD, ROAD_RUN_OUT

    vtab = study.vehicles[0] if hasattr(study, "vehicles") else study.vehicle
    if vtab.get("type") != "h20_44":
        raise ValueError(f"[vehicle] type must be 'h20_44' for this study; got {vtab!r}")
    lane = float(vtab.get("lane_offset", 0.0))
    # the study's road frame (vbi_backends.study.plan.road_frame): the deck at
    # [road] approach or APPROACH_BOUND, whatever the speeds (one road per sample)
    approach = float(study.road.get("approach", APPROACH_BOUND))
    dx = float(study.road.get("dx", 0.05))
    paths = np.unique(np.round(lane + np.asarray(vehicle.wheel_y, dtype=float), 12))
    patch = study.tyre_patch(task)
    # one road per sample for every tyre model (the widest patch), in the study's frame;
    # the frame's lead ROAD_LEAD leaves room for the longest patch at the start
    half_w = max(0.5 * _patch_size(vehicle, t)[1] for t in study.tyres or (patch,))
    length = ROAD_LEAD + approach + bridge.length + ROAD_RUN_OUT
    seed = task.seed_sequence(study.seed)
    road = _paper_road(study.road["class"], task.description, tuple(paths), length, dx,
                       half_w, ROAD_LEAD, seed.entropy, seed.spawn_key)
    start = run_in_start(vehicle, task.speed, lane, approach)
    return vbi.Scenario(bridge=bridge, passes=[vbi.VehiclePass(vehicle, task.speed, lane, start)],
                        road=road, bumps=[vbi.Bump(**b) for b in study.bumps],
                        approach=approach, tyre_patch=patch)


def _patch_size(vehicle: Any, tyre: Any) -> tuple[float, float]:
    """Longest patch length and widest patch width (m) of a tyre model on ``vehicle``."""
    if tyre == "point":
        return 0.0, 0.0
    if tyre == "vehicle":
        return float(np.max(vehicle.patch_length)), float(np.max(vehicle.patch_width))
    return float(tyre[0]), float(tyre[1])


@functools.lru_cache(maxsize=128)
def _paper_road(road_class: str, description: str, paths: tuple[float, ...], length: float,
                dx: float, half_w: float, half_l: float, entropy: int,
                spawn_key: tuple[int, ...]) -> Any:
    """The road of :func:`_paper_scenario`, cached per process by every input (each speed
    and backend of a sample reads the same road; a ``"surface"`` strip takes ~0.15 s);
    its arrays are read-only."""
    import roadsurf as rs
    from vbi_backends.study.definition import fit_model, is_fit_description
    from vbi_backends.study.simulation import fitted_coherence

    psd = rs.ISO8608(road_class)
    seed = np.random.SeedSequence(entropy, spawn_key=spawn_key)
    if description == "surface" and half_w > 0:
        # the 2D surface under the patches; its wheel-path rows are the isotropic tracks
        road = rs.surface_strip(psd, np.asarray(paths), length, dx, half_width=half_w,
                                dy=0.05, seed=seed)
    else:
        # "fit": the closed form fitted at the track separation, the isotropic noise
        coherence = (fitted_coherence(psd, paths, fit_model(description, {}))
                     if is_fit_description(description) else description)
        road = rs.tracks(psd, np.asarray(paths), length, dx, coherence=coherence,
                         seed=seed)
    if half_l > 0:   # room for the rear patch at the start: the road starts at -half_l
        road = rs.Tracks(x=road.x - half_l, y=road.y, z=road.z, psd=road.psd,
                         coherence=road.coherence, seed=road.seed, meta=road.meta)
    for arr in (road.x, road.y, road.z):
        arr.setflags(write=False)
    return road


def _paper_metrics(res: Any) -> dict[str, float]:
    """The metrics of one paper-study crossing (the study's own rule: on the deck,
    :func:`vbi_backends.study.simulation.metric_value`)."""
    from vbi_backends.study.simulation import metric_value

    has_m = res.moment is not None and len(res.moment_x) > 0
    out = {"daf_deflection": res.daf("deflection"),
           "daf_moment": res.daf("moment") if has_m else math.nan}
    for q in ("max_contact_force", "dlc", "liftoff_count", "body_acc_rms", "body_acc_rms_wk",
              "body_roll_acc_rms", "body_pitch_acc_rms"):
        out[q] = metric_value(res, q)
    return out


def run_in_start(vehicle: Any, speed: float, lane: float, approach: float) -> float:
    """Road coordinate (m) where a truck at ``speed`` starts so that it runs in for its
    own settling time before the deck at ``approach``: ``approach - run_in(speed)``
    (:func:`vbi_backends.motion.run_in_approach`), never below 0."""
    import vbi_backends as vbi
    from vbi_backends.motion import run_in_approach

    return max(0.0, approach - run_in_approach([vbi.VehiclePass(vehicle, speed, lane)]))


def study_dict(bridge: str, road_class: str, samples: int, speeds: list[float],
               seed: int = 20130801, *, tyres: tuple[Any, ...] = (TYRE,),
               backends: tuple[str, ...] = BACKENDS) -> dict[str, Any]:
    """The study definition (the same tables as a ``vbi study`` TOML file): the tyre
    models ``tyres`` (``[grid] tyres``) on ``backends``."""
    return {
        "study": {"name": f"paper-{bridge}-{road_class}", "seed": seed, "samples": samples,
                  "title": f"Seed paper study: {BRIDGES[bridge]}, ISO class {road_class}, "
                           "H20-44"},
        "grid": {"speeds": speeds, "descriptions": list(DESCRIPTIONS),
                 "backends": list(backends), "tyres": list(tyres)},
        # no approach: the run-in rule (the truck reaches its stationary response first)
        "road": {"class": road_class, "dx": 0.05},
        "bridge": {"type": "preset", "name": bridge},
        "vehicle": {"type": "h20_44", "lane_offset": 0.0},
        # the tyre reads the road over its contact patch ([grid] tyres): "surface" is then
        # the 2D surface under the patches, the line descriptions read the width through
        # the lateral transfer (vbi_backends.patch): the same tyre model on every road
        "outputs": {"quantities": ["daf_deflection", "daf_moment", "max_contact_force", "dlc",
                                   "liftoff_count", "body_acc_rms", "body_acc_rms_wk",
                                   "body_roll_acc_rms", "body_pitch_acc_rms"]},
        "summary": {"reference": REFERENCE, "confidence": 0.95,
                    "reference_tyre": TYRE if TYRE in tyres else str(tyres[0])},
        # the metrics read the recorded points: no bridge DOF history (memory, copies)
        "backend_options": {b: {"store_dofs": False} for b in backends},
        "task": {"function": "validation.paper_study:paper_task"},
    }


def full_grid(samples: int = 30, n_speeds: int = 6) -> dict[str, int]:
    """Crossings per backend of the full-mode study: classes A and B with the study's tyre
    on every backend, the :data:`TYRE_CLASSES` with point contact too on
    :data:`TYRE_BACKENDS` (2 bridges each)."""
    out = dict.fromkeys(BACKENDS, 0)
    per = len(BRIDGES) * samples * n_speeds * len(DESCRIPTIONS)
    for cl in ("A", "B", "C"):
        tyred = cl in TYRE_CLASSES
        for b in (TYRE_BACKENDS if tyred else BACKENDS):
            out[b] += per * (2 if tyred else 1)
    return out


def study_toml(d: dict[str, Any], prefix: str = "") -> str:
    """The study dict as TOML text (what ``vbi study <file>`` reads).

    Parameters
    ----------
    d : dict
        Tables of :func:`study_dict`: ``{table: {key: value}}``, values JSON scalars or
        lists (written as TOML values), nested dicts written as sub-tables (e.g.
        ``[backend_options.modal]``; names with a dash are quoted).
    prefix : str
        Dotted name of the enclosing table (the recursion; ``""`` at the top).

    Returns
    -------
    str
        TOML that :func:`tomllib.loads` reads back as ``d``.
    """
    lines = []
    for sec, tab in d.items():
        name = f"{prefix}{json.dumps(sec) if '-' in sec else sec}"
        lines.append(f"[{name}]")
        subs = {k: v for k, v in tab.items() if isinstance(v, dict)}
        for k, v in tab.items():
            if not isinstance(v, dict):
                lines.append(f"{k} = {json.dumps(v)}")
        lines.append("")
        if subs:
            lines.append(study_toml(subs, f"{name}."))
    return "\n".join(lines)


def run(out: Path, figures: Path, *, quick: bool, workers: int | None = None,
        executor: Any = None, dpi: int = 80) -> dict[str, Any]:
    """Run the study (every bridge and class) and return the report pieces.

    Returns a dict with ``markdown`` (the report section), ``figures`` and ``runtime``.
    """
    st = require("vbi_backends.study")
    be = require("vbi_backends.backends")
    missing = [b for b in BACKENDS if b not in be.backends()]
    if missing:
        raise NotRun(f"backends not registered: {', '.join(missing)}")
    require("roadsurf", "tracks")
    classes = ["C"] if quick else ["A", "B", "C"]
    samples = 5 if quick else 30
    speeds = [10.0, 35.0] if quick else [10.0, 15.0, 20.0, 25.0, 30.0, 35.0]
    results: dict[tuple[str, str], list[dict[str, Any]]] = {}
    timings: dict[tuple[str, str], float] = {}
    task_seconds: dict[str, list[float]] = {b: [] for b in BACKENDS}
    for bridge in BRIDGES:
        for cl in classes:
            d = (study_dict(bridge, cl, samples, speeds, tyres=("point", TYRE),
                            backends=TYRE_BACKENDS) if cl in TYRE_CLASSES
                 else study_dict(bridge, cl, samples, speeds))
            study = st.Study.from_dict(d, source="validation/paper_study.py")
            folder = out / "study-runs" / study.name
            # computed afresh: the store's fingerprint covers the study and the task
            # function's name, not the backends' code, so a kept folder would resume
            # results of an older solver into a report that says "measured by this run"
            shutil.rmtree(folder, ignore_errors=True)
            folder.mkdir(parents=True, exist_ok=True)
            (folder / "study.toml").write_text(study_toml(d))
            t0 = time.perf_counter()
            # "spawn": a forked worker of a parent that already ran numba's parallel
            # threading layer (the surface cases) dies on the "surface" description
            runres = st.run_study(study, folder, workers=workers, executor=executor,
                                  write_outputs=False, progress=False,
                                  mp_context=None if executor is not None else "spawn")
            timings[(bridge, cl)] = time.perf_counter() - t0
            task_id = require("vbi_backends.study.identity").task_identity(paper_task)
            store = st.StudyStore(folder, study, task_id)
            try:
                rows = st.summary.with_task_fields(study, store.rows(study.tasks()))
                for k, el in store.conn.execute("SELECT key, elapsed FROM tasks"):
                    task_seconds[k.split("|")[3]].append(float(el))
            finally:
                store.close()
            if runres.n_failed_total:
                bad = [r for r in rows if r["status"] != "ok"][:3]
                raise RuntimeError(f"{runres.n_failed_total} study tasks failed, e.g. "
                                   + "; ".join(str(r["error"]).splitlines()[0] for r in bad))
            results[(bridge, cl)] = rows
    main = {k: [r for r in rows if r.get("tyre", TYRE) == TYRE] for k, rows in results.items()}
    figs = _figures(main, speeds, figures, dpi)
    md = _markdown(main, speeds, classes, samples, timings, task_seconds, figs)
    md += tyre_markdown(results, speeds)
    return {"markdown": md, "figures": figs, "runtime": sum(timings.values()),
            "timings": timings, "task_seconds": task_seconds, "results": results,
            "speeds": speeds, "samples": samples, "classes": classes}


# ---------------------------------------------------------------------------------------
def _vals(rows, metric, **where) -> np.ndarray:
    """Metric values of the rows matching ``where``, ordered by sample."""
    sel = [r for r in rows if all(r[k] == v for k, v in where.items())]
    sel.sort(key=lambda r: r["sample"])
    return np.array([r["metrics"].get(metric, math.nan) for r in sel], dtype=float)


def _paired(rows, metric, speed, desc, ref, backend="coupled-fem"):
    from vbi_backends.study import paired_difference

    x = _vals(rows, metric, speed=speed, description=desc, backend=backend)
    y = _vals(rows, metric, speed=speed, description=ref, backend=backend)
    return paired_difference(x, y, 0.95)


def _band(ax, speeds, rows, metric, label, color, style="o-", dodge=0.0, **where):
    """Median and 5-95 % band vs speed; ``style`` and ``dodge`` (m/s) keep series that
    coincide (modal on coupled-fem) visible."""
    arr = np.array([_vals(rows, metric, speed=s, **where) for s in speeds])
    if arr.size == 0 or np.all(np.isnan(arr)):
        return
    p5, p50, p95 = (np.nanpercentile(arr, q, axis=1) for q in (5, 50, 95))
    ax.plot(np.asarray(speeds) + dodge, p50, style, ms=3, color=color, label=label,
            mfc="none")
    ax.fill_between(speeds, p5, p95, color=color, alpha=0.15)


def _figures(results, speeds, figures: Path, dpi: int) -> list[str]:
    import matplotlib.pyplot as plt

    figures.mkdir(parents=True, exist_ok=True)
    names = []
    for (bridge, cl), rows in results.items():
        fig, ax = plt.subplots(2, 3, figsize=(12, 6.2))
        panels = [("daf_deflection", "DAF midspan deflection"), ("daf_moment", "DAF midspan "
                  "moment"), ("max_contact_force", "max contact force, N"),
                  ("body_acc_rms", "body bounce acc. RMS, m/s^2"),
                  ("body_roll_acc_rms", "body roll acc. RMS, rad/s^2"), ("dlc", "DLC")]
        for a, (m, lab) in zip(ax.ravel(), panels):
            for i, desc in enumerate(DESCRIPTIONS):
                _band(a, speeds, rows, m, desc, f"C{i}", description=desc,
                      backend="coupled-fem")
            a.set_title(lab, fontsize=9)
            a.set_xlabel("speed, m/s", fontsize=8)
        ax[0, 0].legend(fontsize=7)
        fig.suptitle(f"{BRIDGES[bridge]}, class {cl}, coupled-fem: median and 5-95 % band "
                     "per road description", fontsize=10)
        fig.tight_layout()
        fname = f"study_{bridge}_{cl}_descriptions.png"
        fig.savefig(figures / fname, dpi=dpi)
        plt.close(fig)
        names.append(fname)
        fig, ax = plt.subplots(1, 3, figsize=(12, 3.4))
        for a, m, lab in zip(ax, ("daf_deflection", "daf_moment", "body_acc_rms"),
                             ("DAF deflection", "DAF moment", "body bounce acc. RMS")):
            for i, b in enumerate(BACKENDS):
                _band(a, speeds, rows, m, b, f"C{i}", description=REFERENCE, backend=b,
                      style=("o", "s", "^", "D")[i] + ("-", "--", ":", "-.")[i],
                      dodge=0.15 * (i - 1.5))
            a.set_title(lab, fontsize=9)
            a.set_xlabel("speed, m/s", fontsize=8)
        ax[0].legend(fontsize=7)
        fig.suptitle(f"{BRIDGES[bridge]}, class {cl}: backends on the same 2D-surface roads",
                     fontsize=10)
        fig.tight_layout()
        fname = f"study_{bridge}_{cl}_backends.png"
        fig.savefig(figures / fname, dpi=dpi)
        plt.close(fig)
        names.append(fname)
        fig, ax = plt.subplots(1, 3, figsize=(12, 3.4))
        for a, m in zip(ax, ("daf_deflection", "body_acc_rms", "body_roll_acc_rms")):
            for i, desc in enumerate(d for d in DESCRIPTIONS if d != REFERENCE):
                pd = [_paired(rows, m, s, desc, REFERENCE) for s in speeds]
                off = (i - 2) * 0.4
                a.errorbar(np.array(speeds) + off, [p.mean for p in pd],
                           yerr=[[p.mean - p.low for p in pd], [p.high - p.mean for p in pd]],
                           fmt="o", ms=3, capsize=2, color=f"C{i}", label=f"{desc} - surface")
            a.axhline(0, color="k", lw=0.7)
            a.set_title(f"paired difference: {m}", fontsize=9)
            a.set_xlabel("speed, m/s", fontsize=8)
        ax[0].legend(fontsize=7)
        fig.suptitle(f"{BRIDGES[bridge]}, class {cl}, coupled-fem: mean paired difference "
                     "vs the full 2D surface, 95 % CI", fontsize=10)
        fig.tight_layout()
        fname = f"study_{bridge}_{cl}_paired.png"
        fig.savefig(figures / fname, dpi=dpi)
        plt.close(fig)
        names.append(fname)
    return names


def tyre_markdown(results, speeds) -> str:
    """The tyre effect as its own paired factor: ``vehicle - point`` per description on the
    studies with the tyre dimension (coupled-fem, the same road per sample)."""
    from vbi_backends.study import paired_difference

    out = []
    for (bridge, cl), rows in results.items():
        if not any(r.get("tyre") == "point" for r in rows):
            continue
        hdr = ["speed (m/s)", "metric"] + [f"{d}: {TYRE} - point" for d in DESCRIPTIONS]
        body = []
        for s in speeds:
            for m in ("daf_deflection", "daf_moment", "body_acc_rms", "body_roll_acc_rms"):
                r = [s, m]
                for d in DESCRIPTIONS:
                    w = dict(speed=s, description=d, backend="coupled-fem")
                    p = paired_difference(_vals(rows, m, tyre=TYRE, **w),
                                          _vals(rows, m, tyre="point", **w), 0.95)
                    r.append(f"{fmt(p.mean)} [{fmt(p.low)}, {fmt(p.high)}]")
                body.append(r)
        out.append(f"#### The tyre model as a paired factor: {BRIDGES[bridge]}, ISO class "
                   f"{cl}\n")
        out.append("coupled-fem, the H20-44's AASHTO patches (`tyre = \"vehicle\"`) minus "
                   "point contact on the same road of each sample, mean [95 % CI]; the line "
                   "descriptions read the patch width through the lateral transfer, "
                   "`surface` through its lines across the patch:\n")
        out.append(md_table(hdr, body) + "\n")
    return "\n".join(out)


def _markdown(results, speeds, classes, samples, timings, task_seconds, figs) -> str:
    out = []
    for (bridge, cl), rows in results.items():
        out.append(f"#### {BRIDGES[bridge]}, ISO class {cl}\n")
        for f in figs:
            if f.startswith(f"study_{bridge}_{cl}_"):
                out.append(f"![{f}](figures/{f})\n")
        # DAF table per description (coupled-fem)
        hdr = ["speed (m/s)"] + [f"DAF defl. {d}" for d in DESCRIPTIONS] + \
              [f"DAF mom. {d}" for d in DESCRIPTIONS]
        body = []
        for s in speeds:
            r = [s]
            for m in ("daf_deflection", "daf_moment"):
                for d in DESCRIPTIONS:
                    v = _vals(rows, m, speed=s, description=d, backend="coupled-fem")
                    r.append(f"{np.nanmean(v):.3f} [{np.nanpercentile(v, 5):.3f}, "
                             f"{np.nanpercentile(v, 95):.3f}]")
            body.append(r)
        out.append("coupled-fem, mean [5 %, 95 %] over the samples:\n")
        out.append(md_table(hdr, body) + "\n")
        hdr = ["speed", "metric"] + [f"{d} - surface: mean [95 % CI]"
                                     for d in DESCRIPTIONS if d != REFERENCE]
        body = []
        for s in speeds:
            for m in ("daf_deflection", "daf_moment", "body_acc_rms", "body_roll_acc_rms",
                      "max_contact_force", "dlc"):
                r = [s, m]
                for d in DESCRIPTIONS:
                    if d == REFERENCE:
                        continue
                    p = _paired(rows, m, s, d, REFERENCE)
                    r.append(f"{fmt(p.mean)} [{fmt(p.low)}, {fmt(p.high)}]")
                body.append(r)
        out.append("Paired differences against the full 2D surface (coupled-fem, same "
                   "random surface per sample):\n")
        out.append(md_table(hdr, body) + "\n")
        hdr = ["speed", "metric"] + [f"{d} - isotropic: mean [95 % CI]" for d in DESCRIPTIONS
                                     if d.startswith("fit")]
        body = []
        for s in speeds:
            for m in ("daf_deflection", "daf_moment", "body_acc_rms", "body_roll_acc_rms"):
                body.append([s, m] + [
                    "{} [{}, {}]".format(*(fmt(v) for v in (p.mean, p.low, p.high)))
                    for p in (_paired(rows, m, s, d, "isotropic") for d in DESCRIPTIONS
                              if d.startswith("fit"))])
        out.append("The coherence model's own error (conclusion 3): tracks from the fitted "
                   "closed form minus the `isotropic` tracks of the same noise and tyre "
                   "(coupled-fem):\n")
        out.append(md_table(hdr, body) + "\n")
        ran = [b for b in BACKENDS[1:] if any(r["backend"] == b for r in rows)]
        hdr = ["speed", "metric"] + [f"{b} - coupled-fem" for b in ran]
        body = []
        from vbi_backends.study import paired_difference
        for s in speeds:
            for m in ("daf_deflection", "daf_moment", "body_acc_rms"):
                r = [s, m]
                y = _vals(rows, m, speed=s, description=REFERENCE, backend="coupled-fem")
                for b in ran:
                    p = paired_difference(_vals(rows, m, speed=s, description=REFERENCE,
                                                backend=b), y, 0.95)
                    r.append(f"{fmt(p.mean)} [{fmt(p.low)}, {fmt(p.high)}]")
                body.append(r)
        out.append("Backends against coupled-fem on the same 2D-surface roads "
                   "(mean paired difference [95 % CI]). `modal` keeps 20 modes WITH the "
                   "static correction (the residual flexibility of the dropped modes, its "
                   "default): its column is the dynamic truncation of the modes above the "
                   "20th, a numerical error of the reduced model, not a modelling choice "
                   "(verified: |DAF difference| <= 0.0015 for deflection and moment on both "
                   "presets at 10-35 m/s, tests/test_modal.py, docs/fem.md); without the "
                   "correction the moment DAF was +0.018 to +0.059 too high from truncation "
                   "alone. `planar` and `vertical` differ by MODEL (the equivalent beam):\n")
        out.append(md_table(hdr, body) + "\n")
        lift = sum(r["metrics"].get("liftoff_count", 0) for r in rows)
        out.append(f"Lift-off events over all {len(rows)} crossings of this study: "
                   f"{lift:g}.\n")
    tt = [[b, len(v), float(np.mean(v)) if v else math.nan, float(np.sum(v)) if v else 0.0]
          for b, v in task_seconds.items()]
    out.append("Task cost (worker seconds, measured by the store):\n")
    out.append(md_table(["backend", "tasks", "mean s / task", "total s"], tt) + "\n")
    out.append("Wall-clock per study: " + ", ".join(
        f"{b} class {c}: {t:.0f} s" for (b, c), t in timings.items()) + "\n")
    return "\n".join(out)


def bridges_table() -> str:
    """Properties and first natural frequencies of the two preset decks (measured here)."""
    rows = []
    for name, desc in BRIDGES.items():
        br = _preset(name)
        f = br.eigen(6)[0]
        m = br.material
        eq = br.equivalent_beam()
        fe = eq.eigen(3)[0]
        rows.append([name, desc, br.n_dof, f"{br.length:g} x {br.y_max - br.y_min:g}",
                     m.get("thickness", "-"), ", ".join(f"{v:.2f}" for v in f),
                     ", ".join(f"{v:.2f}" for v in fe)])
    veh = require("vbi_backends.vehicles").h20_44()
    fv = ", ".join(f"{v:.2f}" for v in veh.eigenfrequencies())
    return (md_table(["preset", "description", "DOFs", "deck (m)", "slab thickness (m)",
                      "first 6 frequencies, 3D deck (Hz)",
                      "first 3, equivalent beam (Hz, planar/vertical)"], rows)
            + f"\n\nH20-44 truck (seed Table 1, 7 DOF, {veh.mass:g} kg): natural frequencies "
            f"{fv} Hz.\n")


def liftoff_demo(figures: Path, dpi: int = 80) -> dict[str, Any]:
    """H20-44 over a 40 mm x 1 m plank at the girder bridge's midspan, every backend."""
    import matplotlib.pyplot as plt

    import vbi_backends as vbi

    be = require("vbi_backends.backends")
    br = _preset("girder_bridge")
    veh = vbi.vehicles.h20_44()
    approach, v = 30.0, 20.0
    bump = vbi.Bump(x=approach + br.length / 2, height=0.04, length=1.0, shape="rectangular")
    rows, res = [], {}
    for name in BACKENDS:
        if name not in be.backends():
            rows.append([name, "not run (backend not registered)", "-", "-", "-"])
            continue
        # a plank's two jumps need a tyre patch (a point contact is refused)
        sc = vbi.Scenario(bridge=br, vehicle=veh, speed=v, approach=approach, bumps=[bump],
                          tyre_patch="vehicle")
        sc0 = vbi.Scenario(bridge=br, vehicle=veh, speed=v, approach=approach,
                           tyre_patch="vehicle")
        r = vbi.simulate(sc, backend=name)
        r0 = vbi.simulate(sc0, backend=name)
        lo = r.tyre_liftoff()          # per tyre on every backend, as the study metrics
        res[name] = r
        rows.append([name, ", ".join(str(int(c)) for c in lo.count),
                     ", ".join(f"{1e3 * d:.1f}" for d in lo.duration),
                     f"{r.daf():.3f} (smooth {r0.daf():.3f})",
                     f"{r.max_tyre_force(window='all') / 1e3:.1f}"])
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.3))
    for i, (name, r) in enumerate(res.items()):
        on = (r.t * v + veh.length > bump.x - 8) & (r.t * v < bump.x + 8)
        lab = r.static_wheel_load
        k = 0  # front (left) wheel / front axle
        ax[0].plot(r.t[on], r.contact_force[on, k] / lab[k], lw=2 - 0.3 * i, label=name)
        ax[1].plot(r.t, 1e3 * r.displacement[:, 0], lw=2 - 0.3 * i, label=name)
        if name == "coupled-fem":
            for a, b in r.liftoff().intervals[0]:
                ax[0].axvspan(a, b, color="0.85")
    ax[0].set_xlabel("t, s")
    ax[0].set_ylabel("front wheel force / static load")
    ax[0].set_title("grey: coupled-fem front-left wheel airborne", fontsize=8)
    ax[0].legend(fontsize=7)
    ax[1].set_xlabel("t, s")
    ax[1].set_ylabel("midspan displacement, mm")
    fig.suptitle("H20-44 at 20 m/s over a 40 mm x 1 m plank at midspan, girder bridge, smooth "
                 "road", fontsize=9)
    fig.tight_layout()
    figures.mkdir(parents=True, exist_ok=True)
    fname = "study_liftoff_bump.png"
    fig.savefig(figures / fname, dpi=dpi)
    plt.close(fig)
    table = md_table(["backend", "lift-off events per tyre", "airborne time per tyre (ms)",
                      "DAF deflection", "max tyre contact force (kN)"], rows)
    if "coupled-fem" in res:
        lo = res["coupled-fem"].tyre_liftoff()
        statement = (f"*Supported:* coupled-fem shows {lo.total} lift-off event(s) "
                     f"(airborne {', '.join(f'{1e3 * d:.1f}' for d in lo.duration)} ms per "
                     "tyre); the unilateral contact itself is verified against an independent "
                     "solution in the liftoff-bump case." if lo.total else
                     "*Not shown:* no lift-off occurred with this bump.")
    else:
        statement = "*Not run:* coupled-fem not available."
    return {"figure": fname, "table": table, "statement": statement}
