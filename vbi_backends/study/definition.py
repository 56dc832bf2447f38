"""Study definitions: the TOML file, its validation, the task grid and the seeds.

A study is a paired Monte Carlo comparison. Its grid is
``samples x speeds x descriptions x backends`` (x ``vehicles x lane_offsets``, x
``tyres`` when the file lists them); every cell of the grid is one
:class:`Task` (one vehicle crossing simulated by one backend). Sample ``i`` uses
the random road drawn from ``SeedSequence(seed, spawn_key=(i,))`` (the ``i``-th
child of the study seed, the same as ``SeedSequence(seed).spawn(n)[i]``) for every
description, speed and backend, so differences between descriptions or backends
are *paired* and their confidence intervals are tight.

The file format is documented in ``docs/studies.md``; a complete example is the
built-in demo study (:func:`demo_study_path`). Every table is checked strictly:
an unknown key, an empty grid, an unknown description, backend or output
quantity, or a sample count below one raise :class:`StudyError` (a
:class:`ValueError`) naming the key, the value and what is allowed.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import math
import os
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

import roadsurf as rs

from .. import __version__, builders
from ..builders import DESCRIPTIONS, METRICS

try:  # Python >= 3.11
    import tomllib
except ImportError:  # pragma: no cover - Python 3.10 (the tomli dependency)
    import tomli as tomllib

__all__ = [
    "DEFAULT_FIT_MODEL",
    "FIT_DESCRIPTION",
    "Study",
    "StudyError",
    "Task",
    "default_error_band",
    "demo_study_path",
    "fit_model",
    "is_fit_description",
    "load_study",
    "resolve_callable",
    "tyre_label",
]


class StudyError(ValueError):
    """A study file or study option that is not valid (a :class:`ValueError`)."""


#: Metrics of a study without ``[outputs] quantities`` (the rotations are asked for by name).
DEFAULT_QUANTITIES: tuple[str, ...] = tuple(q for q in METRICS if q not in (
    "body_roll_acc_rms", "body_pitch_acc_rms", "element_moment"))

_SECTIONS = ("study", "grid", "road", "bridge", "vehicle", "vehicles", "vehicle_groups",
             "traffic", "bumps", "scenario", "outputs", "summary", "backend_options", "task",
             "fit")
_STUDY_KEYS = ("name", "title", "seed", "samples")
_GRID_REQUIRED = ("speeds", "descriptions", "backends")
_GRID_KEYS = (*_GRID_REQUIRED, "vehicles", "lane_offsets", "tyres")
_ROAD_KEYS = (*builders.ROAD_SPECTRUM_KEYS, "dx", "approach", "measured", "measured_offsets")
_OUTPUT_KEYS = ("quantities", "points", "time_histories", "elements")
_SUMMARY_KEYS = ("reference", "reference_backend", "reference_vehicle", "reference_lane",
                 "reference_tyre", "confidence", "percentiles", "error_band", "margins")
#: The ``fit`` road description: tracks from the closed-form coherence model fitted to the
#: study spectrum's isotropic coherence at the study's track separations
#: (:func:`roadsurf.fit_coherence`), model ``[fit] model`` (default :data:`DEFAULT_FIT_MODEL`);
#: ``"fit:<model>"`` names another model of :func:`roadsurf.coherence_models` directly.
FIT_DESCRIPTION = "fit"
DEFAULT_FIT_MODEL = "bessel"
#: Tyre models of ``[grid] tyres`` besides a ``[length, width]`` pair (m).
TYRE_NAMES = ("point", "vehicle")
#: Scenario settings a study may set (``extra_time`` is excluded: the road length
#: would then depend on the speed, breaking the pairing of samples across speeds).
_SCENARIO_KEYS = ("dt", "envelopment", "tyre_patch", "retained_modes", "gravity")

#: Keys of a vehicle table that place the vehicle (not arguments of its factory):
#: ``lane_offset``, ``start`` (m), ``direction`` (1 or -1), ``speed_profile`` (a table,
#: :func:`builders.build_speed_profile` from the task's speed), ``cg_height`` (m),
#: ``gross_weight`` (N: the vehicle scaled by :func:`vbi_backends.traffic.scale_vehicle`).
PLACEMENT_KEYS = ("lane_offset", "start", "direction", "speed_profile", "cg_height",
                  "gross_weight")

#: Task function used when the study file has no ``[task]`` table.
DEFAULT_TASK = "vbi_backends.study.tasks:simulate_task"


def demo_study_path() -> Path:
    """Path of the built-in demo study (``vbi study`` with no file runs it)."""
    return Path(str(resources.files("vbi_backends") / "data" / "studies" / "demo.toml"))


# ----------------------------------------------------------------------------
# Tasks
# ----------------------------------------------------------------------------

@dataclass(frozen=True, order=True)
class Task:
    """One cell of the study grid: one crossing on one backend.

    Ordering (``sorted(tasks)``) is the grid order: sample, then speed, then
    description, then backend, then (if the grid has them) vehicle and lane
    offset, as listed in the study file.

    Attributes
    ----------
    index : tuple of int
        ``(sample, speed index, description index, backend index)`` (4 items), plus
        ``(vehicle index, lane index)`` when the grid has ``vehicles`` or
        ``lane_offsets``, plus ``(tyre index,)`` when it has ``tyres``.
    sample : int
        Monte Carlo sample number, 0-based; selects the random road.
    speed : float
        Vehicle speed, m/s.
    description : str
        Road surface description (see :data:`DESCRIPTIONS`).
    backend : str
        Interaction backend name.
    vehicle : str
        Name of the grid's vehicle entry (``[grid] vehicles``), "" without one.
    lane : float or None
        Lateral shift of the vehicles (``[grid] lane_offsets``, m), None without one.
    tyre : str
        Label of the grid's tyre model (``[grid] tyres``: ``"point"``, ``"vehicle"`` or
        ``"<L>x<W>"`` in m, :func:`tyre_label`), "" without one.
    """

    index: tuple[int, ...]
    sample: int = field(compare=False)
    speed: float = field(compare=False)
    description: str = field(compare=False)
    backend: str = field(compare=False)
    vehicle: str = field(default="", compare=False)
    lane: float | None = field(default=None, compare=False)
    tyre: str = field(default="", compare=False)

    @property
    def has_vehicle_dims(self) -> bool:
        """Whether the index holds the vehicle and lane indices."""
        return len(self.index) in (6, 7)

    @property
    def has_tyre_dim(self) -> bool:
        """Whether the index holds the tyre index (the last item)."""
        return len(self.index) in (5, 7)

    @property
    def extra_letters(self) -> str:
        """One letter per index item after the first four: ``a`` (vehicle), ``l`` (lane),
        ``t`` (tyre)."""
        return ("al" if self.has_vehicle_dims else "") + ("t" if self.has_tyre_dim else "")

    @property
    def key(self) -> str:
        """Stable text key ``"sample|speed|description|backend"`` (speed as ``repr``),
        with ``"|vehicle|lane"`` appended (lane as ``repr``) when the grid has the
        vehicle / lane dimensions and ``"|tyre"`` when it has the tyre dimension (so the
        keys of a study without them never change)."""
        base = f"{self.sample}|{self.speed!r}|{self.description}|{self.backend}"
        if self.has_vehicle_dims:
            base = f"{base}|{self.vehicle}|{self.lane!r}"
        if self.has_tyre_dim:
            base = f"{base}|{self.tyre}"
        return base

    def seed_sequence(self, study_seed: int) -> np.random.SeedSequence:
        """The road seed of this task's sample: ``SeedSequence(study_seed, spawn_key=(sample,))``.

        It depends on the sample only, never on speed, description or backend
        (paired comparisons), and equals ``SeedSequence(study_seed).spawn(n)[sample]``.
        """
        return np.random.SeedSequence(study_seed, spawn_key=(self.sample,))


# ----------------------------------------------------------------------------
# The study
# ----------------------------------------------------------------------------

@dataclass(frozen=True, eq=True)
class Study:
    """A validated study definition (build it with :func:`load_study` or :meth:`from_dict`).

    Attributes
    ----------
    name, title : str
        Short name (used for the default output folder) and report title.
    seed : int
        Study seed (>= 0); sample ``i`` draws its road from
        ``SeedSequence(seed, spawn_key=(i,))``.
    samples : int
        Number of Monte Carlo samples (>= 1).
    speeds : tuple of float
        Vehicle speeds, m/s.
    descriptions : tuple of str
        Road surface descriptions compared.
    backends : tuple of str
        Interaction backends compared.
    road, bridge : dict
        Road spectrum and sampling, bridge factory settings.
    vehicles : tuple of dict
        One table per vehicle (factory ``type``, its keyword arguments,
        ``lane_offset`` and ``start`` in m); all run at the task's speed. The file
        gives either one ``[vehicle]`` table or an array ``[[vehicles]]``.
    bumps : tuple of dict
        Discrete bumps (keyword arguments of :class:`vbi_backends.Bump`).
    scenario : dict
        Extra :class:`vbi_backends.Scenario` settings (``dt``, ``envelopment``,
        ``retained_modes``, ``gravity``).
    quantities : tuple of str
        Metrics reported (keys of :data:`METRICS`).
    points : tuple
        Output sections for the point-dependent metrics: ``"midspan"`` or an
        ``x`` coordinate in m.
    time_histories : bool
        Also store the time histories of every task (NPZ files).
    elements : tuple of int
        Element tags of an imported bridge whose force histories are recorded
        (``element_force@<tag>`` in the time histories; the ``element_moment`` metric
        gives one ``element_moment@<tag>`` column each).
    reference : str
        Reference description of the paired differences in the summary.
    reference_backend : str
        Reference backend of the paired backend differences (default: the
        first backend listed, so list the most faithful model first).
    confidence : float
        Confidence level of the paired-difference intervals (0 < c < 1).
    percentiles : tuple of float
        Percentiles reported in the summary (0..100).
    backend_options : dict
        Per-backend keyword options, ``{backend: {option: value}}``.
    vehicle_sets : tuple of (str, tuple of dict)
        ``[grid] vehicles``: per entry its name and its vehicle tables (a library
        vehicle, a vehicle file or a ``[vehicle_groups.<name>]`` group); empty
        without the dimension (then :attr:`vehicles` is the study's one set).
    lane_offsets : tuple of float
        ``[grid] lane_offsets`` (m): lateral shift added to every vehicle's
        ``lane_offset``; empty without the dimension.
    vehicle_groups : dict
        The ``[vehicle_groups]`` tables as given (name -> list of vehicle tables).
    reference_vehicle : str
        Reference entry of the paired vehicle differences (default: the first).
    reference_lane : float or None
        Reference lane offset of the paired lane differences (default: the first).
    traffic : dict
        The ``[traffic]`` table (:class:`vbi_backends.traffic.Traffic`): random
        vehicles per sample instead of fixed ones; empty without it. :attr:`vehicles`
        then holds one table per vehicle type.
    tyres : tuple
        ``[grid] tyres``: the tyre models compared (``"point"``, ``"vehicle"`` or a
        ``(length, width)`` pair in m, the values of ``Scenario(tyre_patch=)``); empty
        without the dimension (then ``[scenario] tyre_patch`` is the study's one model).
        Every tyre model of a sample reads the same road (generated for the longest and
        widest patch of them all), so tyre differences are paired.
    reference_tyre : str
        Label (:func:`tyre_label`) of the reference tyre model of the paired tyre
        differences (default: the first).
    fit : dict
        ``[fit]``: ``{"model": <closed-form coherence model>}`` of the ``fit`` description
        (default :data:`DEFAULT_FIT_MODEL`).
    error_band : dict
        ``[summary] error_band``: metric (quantity name) -> numerical error band of the
        backends, in the metric's unit (see :func:`default_error_band`).
    margins : dict
        ``[summary] margins``: metric -> TOST equivalence margin (default: the error band).
    task : dict
        ``{"function": "module:callable", **options}``: the task function.
    source : str
        The file the study was read from ("" for a dict).
    base_dir : str
        Absolute folder that relative paths in the tables resolve against (the
        study file's folder).
    """

    name: str
    title: str
    seed: int
    samples: int
    speeds: tuple[float, ...]
    descriptions: tuple[str, ...]
    backends: tuple[str, ...]
    road: dict[str, Any]
    bridge: dict[str, Any]
    vehicles: tuple[dict[str, Any], ...]
    bumps: tuple[dict[str, Any], ...] = ()
    scenario: dict[str, Any] = field(default_factory=dict)
    quantities: tuple[str, ...] = DEFAULT_QUANTITIES
    points: tuple[Any, ...] = ("midspan",)
    time_histories: bool = False
    elements: tuple[int, ...] = ()
    reference: str = ""
    reference_backend: str = ""
    confidence: float = 0.95
    percentiles: tuple[float, ...] = (5.0, 50.0, 95.0)
    backend_options: dict[str, dict[str, Any]] = field(default_factory=dict)
    task: dict[str, Any] = field(default_factory=lambda: {"function": DEFAULT_TASK})
    vehicle_sets: tuple[tuple[str, tuple[dict[str, Any], ...]], ...] = ()
    lane_offsets: tuple[float, ...] = ()
    vehicle_groups: dict[str, Any] = field(default_factory=dict)
    reference_vehicle: str = ""
    reference_lane: float | None = None
    traffic: dict[str, Any] = field(default_factory=dict)
    tyres: tuple[Any, ...] = ()
    reference_tyre: str = ""
    fit: dict[str, Any] = field(default_factory=dict)
    error_band: dict[str, float] = field(default_factory=dict)
    margins: dict[str, float] = field(default_factory=dict)
    source: str = field(default="", compare=False)
    base_dir: str = field(default="", compare=False)

    # -- construction ------------------------------------------------------
    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, source: str = "",
                  check_backends: bool = True,
                  base_dir: str | os.PathLike[str] | None = None) -> Study:
        """Validate a parsed study file (the TOML tables as a dict).

        Parameters
        ----------
        data : mapping
            Tables ``study``, ``grid``, ``road``, ``bridge``, ``vehicle`` (or the
            array ``vehicles``) and the
            optional ``bumps``, ``outputs``, ``summary``, ``backend_options``, ``task``.
        source : str
            Where the definition came from (for messages; its folder is the
            default ``base_dir``).
        check_backends : bool
            Check the backend names against :func:`vbi_backends.backends`.
        base_dir : path-like, optional
            Folder that relative paths in the tables resolve against (vehicle
            files, bridge matrix files, coherence fit files). Default: the folder
            of ``source`` when it names a file, else the working directory.

        Raises
        ------
        StudyError
            On any unknown key, missing table, empty grid or invalid value.
        """
        if not isinstance(data, Mapping):
            raise StudyError(f"a study definition must be a table; got {type(data).__name__}")
        _check_sections(data)
        base = _base_dir(source, base_dir)
        grid = _parse_grid(_table(data, "grid"), check_backends, base)
        grid.update(_parse_vehicle_grid(data, grid))
        grid.update(_parse_tyres(data))
        models = _parse_models(data, grid, base)
        if models["traffic"]:
            models["vehicles"] = _check_traffic(models["traffic"], base)
        for _, tables in grid["vehicle_sets"] or ((None, models["vehicles"]),):
            _check_profiles(tables, grid["speeds"])
        _check_measured(_table(data, "road"), grid["descriptions"],
                        _table(data, "study").get("samples"), base)
        fields = {**_parse_head(_table(data, "study"), source), **grid,
                  **models,
                  **_parse_outputs(_table(data, "outputs")),
                  **_parse_summary(_table(data, "summary"), grid),
                  "fit": _parse_fit(data, grid["descriptions"]),
                  "backend_options": _parse_backend_options(_table(data, "backend_options"),
                                                            grid["backends"]),
                  "task": _parse_task(_table(data, "task"))}
        _check_elements(fields)
        try:  # the path keys are text (their files are read by the fingerprint)
            builders.input_files(fields["bridge"], _all_vehicle_tables(fields), (), base)
        except ValueError as exc:
            raise StudyError(str(exc)) from None
        return cls(**fields, source=source, base_dir=str(base))

    # -- derived -----------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The normalised definition as TOML-like tables (JSON-serialisable)."""
        d: dict[str, Any] = {
            "study": {"name": self.name, "title": self.title, "seed": self.seed,
                      "samples": self.samples},
            "grid": {"speeds": list(self.speeds), "descriptions": list(self.descriptions),
                     "backends": list(self.backends)},
            "road": dict(self.road), "bridge": dict(self.bridge),
            "vehicles": [dict(v) for v in self.vehicles],
            "bumps": [dict(b) for b in self.bumps],
            "scenario": dict(self.scenario),
            "outputs": {"quantities": list(self.quantities), "points": list(self.points),
                        "time_histories": self.time_histories},
            "summary": {"reference": self.reference,
                        "reference_backend": self.reference_backend,
                        "confidence": self.confidence,
                        "percentiles": list(self.percentiles)},
            "backend_options": {k: dict(v) for k, v in self.backend_options.items()},
            "task": dict(self.task),
        }
        if self.elements:
            d["outputs"]["elements"] = list(self.elements)
        if self.vehicle_sets:
            d["grid"]["vehicles"] = [name for name, _ in self.vehicle_sets]
            d["vehicle_groups"] = {k: [dict(t) for t in v] for k, v in
                                   self.vehicle_groups.items()}
            d["summary"]["reference_vehicle"] = self.reference_vehicle
        if self.lane_offsets:
            d["grid"]["lane_offsets"] = list(self.lane_offsets)
            d["summary"]["reference_lane"] = self.reference_lane
        if self.vehicle_sets:
            d.pop("vehicles")                   # the sets replace [vehicle] / [[vehicles]]
        if self.traffic:
            d["traffic"] = dict(self.traffic)
            d.pop("vehicles")                   # the traffic's types replace them
        if self.tyres:
            d["grid"]["tyres"] = [list(t) if isinstance(t, tuple) else t for t in self.tyres]
            d["summary"]["reference_tyre"] = self.reference_tyre
        if self.fit:
            d["fit"] = dict(self.fit)
        for k in ("error_band", "margins"):
            if getattr(self, k):
                d["summary"][k] = dict(getattr(self, k))
        return d

    def physics_dict(self) -> dict[str, Any]:
        """The part of the definition a task's result depends on.

        Everything except the grid axes (samples, speeds, descriptions,
        backends), the summary settings and the name/title: a task's metrics are
        a function of this and of the task only. Growing the grid (more samples,
        another speed) therefore keeps the stored tasks valid.
        """
        d = self.to_dict()
        for k in ("grid", "summary"):
            d.pop(k)
        d["study"] = {"seed": self.seed}
        if self.vehicle_sets or self.lane_offsets:
            # NOT a free grid axis: every sample's road is generated for the union of
            # the wheel paths of all vehicles and lanes, so these change every task
            d["vehicle_grid"] = {"vehicles": [[n, [dict(t) for t in tabs]]
                                              for n, tabs in self.vehicle_sets],
                                 "lane_offsets": list(self.lane_offsets)}
        if self.tyres:
            # NOT a free grid axis either: the road covers the longest and widest patch
            d["tyre_grid"] = [list(t) if isinstance(t, tuple) else t for t in self.tyres]
        return d

    def inputs_dict(self) -> dict[str, Any]:
        """The resolved content of everything a task reads besides the tables.

        ``files``: SHA-256 of every file the tables name (vehicle TOML files,
        bridge Matrix Market files, coherence fit files), resolved against
        :attr:`base_dir`; ``vehicles``: SHA-256 of each built vehicle's
        parameters (so an edited library vehicle counts too); ``spectrum``: the
        resolved road spectrum; ``task``: the task function's ``module:qualname``
        and the hash of its source; ``versions``: of vbi_backends and roadsurf.

        Raises
        ------
        StudyError
            If a named file cannot be read or a vehicle cannot be built.
        """
        base = self.base_dir or None
        try:
            tables = _all_vehicle_tables(self.__dict__)
            digests = self.file_digests()
            vehicles = [builders.vehicle_digest(builders.build_vehicle(
                {k: v for k, v in tab.items() if k not in PLACEMENT_KEYS}, base,
                f"vehicles[{i}]")) for i, tab in enumerate(tables)]
        except ValueError as exc:
            raise StudyError(str(exc)) from None
        return {"files": digests, "vehicles": vehicles,
                "spectrum": repr(road_psd(self.road).to_dict()),
                "task": builders.callable_identity(self.task_function()),
                "versions": {"vbi_backends": __version__, "roadsurf": rs.__version__}}

    def file_digests(self) -> dict[str, str]:
        """SHA-256 of every file the tables name, ``{label: hex digest}`` (the ``files``
        of :meth:`inputs_dict`).

        Raises
        ------
        ValueError
            A named file that cannot be read.
        """
        base = self.base_dir or None
        files = builders.input_files(self.bridge, _all_vehicle_tables(self.__dict__),
                                     self.descriptions, base, self.road)
        if self.traffic.get("wim") is not None:
            files["traffic.wim"] = builders.resolve_path(self.traffic["wim"], base,
                                                         "[traffic] wim")
        return {label: builders.file_digest(p, label) for label, p in files.items()}

    @property
    def fingerprint(self) -> str:
        """SHA-256 of :meth:`physics_dict` and :meth:`inputs_dict` as canonical JSON.

        Identifies compatible stores: a study whose tables, named files,
        resolved vehicles, spectrum, task function or package versions differ is
        a different study (``vbi study`` refuses its folder without ``--force``).
        """
        doc = {"physics": self.physics_dict(), "inputs": self.inputs_dict()}
        text = json.dumps(doc, sort_keys=True, separators=(",", ":"), default=repr)
        return hashlib.sha256(text.encode()).hexdigest()

    @property
    def metric_names(self) -> tuple[str, ...]:
        """Metric column names, in output order.

        Point-dependent quantities get one column per output point: the bare
        quantity name for ``"midspan"``, ``"<quantity>@<x>m"`` for a coordinate;
        ``element_moment`` one ``"element_moment@<tag>"`` column per element.
        """
        names: list[str] = []
        for q in self.quantities:
            if q == "element_moment":
                names.extend(f"{q}@{e}" for e in self.elements)
            elif METRICS[q][1]:
                names.extend(metric_name(q, p) for p in self.points)
            else:
                names.append(q)
        return tuple(names)

    @property
    def n_tasks(self) -> int:
        """Number of tasks in the grid."""
        return (self.samples * len(self.speeds) * len(self.descriptions) * len(self.backends)
                * len(self.vehicle_axis) * len(self.lane_axis) * len(self.tyre_axis))

    def grid_text(self) -> str:
        """The grid as one line, every dimension with its size and the product, e.g.
        ``"8 samples x 2 speeds x 2 road descriptions x 2 backends = 64 tasks"`` (with
        ``x V vehicles x L lane offsets`` when the grid has those dimensions)."""
        dims = [(self.samples, "samples"), (len(self.speeds), "speeds"),
                (len(self.descriptions), "road descriptions"), (len(self.backends), "backends")]
        if self.vehicle_sets:
            dims.append((len(self.vehicle_axis), "vehicles"))
        if self.lane_offsets:
            dims.append((len(self.lane_axis), "lane offsets"))
        if self.tyres:
            dims.append((len(self.tyres), "tyre models"))
        return " x ".join(f"{n} {what}" for n, what in dims) + f" = {self.n_tasks} tasks"

    @property
    def has_vehicle_grid(self) -> bool:
        """Whether the grid has the vehicle or lane-offset dimension."""
        return bool(self.vehicle_sets or self.lane_offsets)

    @property
    def tyre_axis(self) -> tuple[str, ...]:
        """Labels of the grid's tyre models (:func:`tyre_label`; ``("",)`` without the
        dimension)."""
        return tuple(tyre_label(t) for t in self.tyres) or ("",)

    def tyre_patch(self, task: Task | None = None) -> Any:
        """The ``Scenario(tyre_patch=)`` value of ``task`` (its ``[grid] tyres`` entry; the
        first one for a task without a tyre label), or ``[scenario] tyre_patch`` (default
        ``"point"``) without the dimension."""
        if self.tyres:
            label = task.tyre if task is not None and task.tyre else self.tyre_axis[0]
            return dict(zip(self.tyre_axis, self.tyres))[label]
        return self.scenario.get("tyre_patch", "point")

    @property
    def vehicle_axis(self) -> tuple[str, ...]:
        """Names of the grid's vehicle entries (``("",)`` without the dimension)."""
        return tuple(n for n, _ in self.vehicle_sets) or ("",)

    @property
    def lane_axis(self) -> tuple[float | None, ...]:
        """The grid's lane offsets, m (``(0.0,)`` with only the vehicle dimension,
        ``(None,)`` with neither)."""
        if self.lane_offsets:
            return self.lane_offsets
        return (0.0,) if self.vehicle_sets else (None,)

    def vehicle_tables(self, task: Task) -> tuple[dict[str, Any], ...]:
        """The vehicle tables of ``task``: its grid entry's tables (or :attr:`vehicles`)
        with the task's lane offset added to each ``lane_offset``."""
        tables = dict(self.vehicle_sets).get(task.vehicle, self.vehicles) if task.vehicle \
            else self.vehicles
        if not task.lane:
            return tuple(dict(t) for t in tables)
        return tuple({**t, "lane_offset": float(t.get("lane_offset", 0.0)) + task.lane}
                     for t in tables)

    def tasks(self) -> list[Task]:
        """All tasks of the grid, in grid order."""
        return list(self.iter_tasks())

    def iter_tasks(self) -> Iterator[Task]:
        """Iterate over the grid in order (sample, speed, description, backend[, vehicle,
        lane][, tyre])."""
        veh = [((a, li), n, lane) for a, n in enumerate(self.vehicle_axis)
               for li, lane in enumerate(self.lane_axis)] if self.has_vehicle_grid \
            else [((), "", None)]
        tyres = list(enumerate(self.tyre_axis)) if self.tyres else [(None, "")]
        for i in range(self.samples):
            for j, v in enumerate(self.speeds):
                for k, d in enumerate(self.descriptions):
                    for m, b in enumerate(self.backends):
                        for vi, name, lane in veh:
                            for ti, tyre in tyres:
                                idx = (i, j, k, m, *vi, *(() if ti is None else (ti,)))
                                yield Task(idx, i, v, d, b, name, lane, tyre)

    def with_overrides(self, **changes: Any) -> Study:
        """A copy with some grid/summary values replaced, re-validated.

        Keyword names: ``samples``, ``speeds``, ``descriptions``, ``backends``,
        ``seed``, ``reference``, ``reference_backend``.
        """
        d = self.to_dict()
        where = {"samples": "study", "seed": "study", "speeds": "grid",
                 "descriptions": "grid", "backends": "grid", "reference": "summary",
                 "reference_backend": "summary"}
        for k, v in changes.items():
            if k not in where:
                raise StudyError(f"cannot override {k!r}; allowed: "
                                 + ", ".join(repr(x) for x in where))
            d[where[k]][k] = list(v) if isinstance(v, (tuple, list)) else v
        if "reference" not in changes and d["summary"]["reference"] not in d["grid"][
                "descriptions"]:
            d["summary"].pop("reference")
        if "reference_backend" not in changes and d["summary"]["reference_backend"] not in d[
                "grid"]["backends"]:
            d["summary"].pop("reference_backend")
        if "fit" in d and FIT_DESCRIPTION not in d["grid"]["descriptions"]:
            d.pop("fit")                        # its description was overridden away
        return Study.from_dict(d, source=self.source, base_dir=self.base_dir or None)

    def task_function(self) -> Callable[..., Any]:
        """The task callable named by ``[task] function``."""
        return resolve_callable(self.task["function"], "[task] function")

    @property
    def task_options(self) -> dict[str, Any]:
        """Keyword options of the task function (``[task]`` minus ``function``)."""
        return {k: v for k, v in self.task.items() if k != "function"}


def metric_name(quantity: str, point: Any) -> str:
    """Column name of a point-dependent metric (see :attr:`Study.metric_names`)."""
    return quantity if point == "midspan" else f"{quantity}@{float(point):g}m"


def load_study(path: str | Path | None = None, *, check_backends: bool = True) -> Study:
    """Read and validate a study TOML file (``None``: the built-in demo study).

    Raises
    ------
    StudyError
        If the file is not valid TOML or not a valid study.
    OSError
        If the file cannot be read.
    """
    p = demo_study_path() if path is None else Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except UnicodeDecodeError as exc:
        raise StudyError(f"study file {str(p)!r} is not a TOML text file (not UTF-8: byte "
                         f"{exc.start})") from None
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(f"study file {str(p)!r} is not valid TOML: {exc}") from None
    return Study.from_dict(data, source=str(p), check_backends=check_backends)


def resolve_callable(spec: str, name: str = "function") -> Callable[..., Any]:
    """Import ``"package.module:callable"`` and return the callable.

    Raises
    ------
    StudyError
        If the module cannot be imported or has no such callable.
    """
    mod_name, _, attr = spec.partition(":")
    try:
        obj: Any = importlib.import_module(mod_name)
        for part in attr.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError) as exc:
        raise StudyError(f"{name} {spec!r} cannot be imported: {exc}") from None
    if not callable(obj):
        raise StudyError(f"{name} {spec!r} is not callable")
    return obj


# ----------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------

def _known_backends() -> list[str]:
    try:
        from vbi_backends import backends as _registry  # the framework's registry
    except ImportError:
        return []
    names = _registry() if callable(_registry) else getattr(_registry, "available", list)()
    return list(names)


def _speed(label: str, v: Any) -> float:
    try:
        return builders.check_speed(label, v)
    except ValueError as exc:
        raise StudyError(str(exc)) from None


def _check_keys(label: str, table: Mapping[str, Any], allowed: tuple[str, ...]) -> None:
    for k in table:
        if k not in allowed:
            raise StudyError(f"{label}: unknown key {k!r}; allowed: "
                             + ", ".join(repr(a) for a in allowed))


def _table(data: Mapping[str, Any], key: str) -> Mapping[str, Any]:
    v = data.get(key, {})
    if not isinstance(v, Mapping):
        raise StudyError(f"[{key}] must be a table; got {v!r}")
    return v


def _nonempty_list(label: str, v: Any) -> list[Any]:
    if not isinstance(v, list):
        raise StudyError(f"{label} must be a list; got {v!r}")
    if not v:
        raise StudyError(f"{label} must not be empty (an empty grid has no tasks)")
    return v


def _unique(label: str, values: Any) -> None:
    seen: list[Any] = []
    for v in values:
        if v in seen:
            raise StudyError(f"{label}: {v!r} is listed twice")
        seen.append(v)


def _integer(label: str, v: Any, *, minimum: int) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
        raise StudyError(f"{label} must be an integer >= {minimum}; got {v!r}")
    if v < minimum:
        raise StudyError(f"{label} must be an integer >= {minimum}; got {v!r}")
    return int(v)


def _positive(label: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise StudyError(f"{label} must be a number > 0; got {v!r}")
    x = float(v)
    if not (math.isfinite(x) and x > 0):
        raise StudyError(f"{label} must be a finite number > 0; got {v!r}")
    return x


def _check_road(road: dict[str, Any]) -> None:
    for k in ("dx", "approach"):
        if k in road:
            if k == "approach" and road[k] == 0:
                continue
            _positive(f"[road] {k}", road[k])
    try:
        builders.road_psd(road)
    except ValueError as exc:
        raise StudyError(f"[road] {exc}") from None


def _check_measured(road: Mapping[str, Any], descriptions: tuple[str, ...], samples: Any,
                    base: Path) -> None:
    """``[road] measured`` / ``measured_offsets`` against the measured descriptions.

    The measured descriptions need the file (read here: a left/right pair);
    a grid of ``"measured"`` only has one road, so it refuses ``samples > 1``.
    """
    used = [d for d in descriptions if d in builders.MEASURED_DESCRIPTIONS]
    if "measured_offsets" in road and "measured" not in road:
        raise StudyError("[road] measured_offsets needs [road] measured (the file)")
    if "measured" not in road:
        if used:
            raise StudyError(f"[grid] descriptions {used[0]!r} needs [road] measured = "
                             "\"pair.erd\" (a left/right pair: ERD, CSV, NPZ or JSON tracks)")
        return
    off = road.get("measured_offsets")
    if off is not None and (not isinstance(off, list) or len(off) != 2 or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            for v in off)):
        raise StudyError(f"[road] measured_offsets must be the two lines' lateral offsets "
                         f"[y_right, y_left] in m; got {off!r}")
    try:
        path = builders.resolve_path(road["measured"], base, "[road] measured")
        builders.read_measured(path, off)
    except ValueError as exc:
        raise StudyError(str(exc)) from None
    if descriptions == ("measured",) and isinstance(samples, int) and samples > 1:
        raise StudyError(f"[study] samples must be 1 when the only description is "
                         f"'measured' (the file is one road); got {samples!r}")


def road_psd(road: Mapping[str, Any]) -> Any:
    """Build the :class:`roadsurf.RoadPSD` of a ``[road]`` table (:func:`builders.road_psd`)."""
    return builders.road_psd(road)


# ----------------------------------------------------------------------------
# The stages of Study.from_dict: one per table
# ----------------------------------------------------------------------------

def _check_sections(data: Mapping[str, Any]) -> None:
    if "driveby" in data:       # the drive-by benchmark's table: its own loader
        raise StudyError("study file: a [driveby] table makes the file a drive-by benchmark; "
                         "run it with vbi study FILE or vbi driveby FILE, load it with "
                         "vbi_backends.driveby.benchmark.driveby_study")
    _check_keys("study file", data, _SECTIONS)
    for req in ("study", "grid", "road", "bridge"):
        if req not in data:
            raise StudyError(f"study file: missing table [{req}]")
    grid = data.get("grid", {})
    given = [k for k, here in (("[vehicle]", "vehicle" in data),
                               ("[[vehicles]]", "vehicles" in data),
                               ("[grid] vehicles", isinstance(grid, Mapping)
                                and "vehicles" in grid),
                               ("[traffic]", "traffic" in data)) if here]
    if len(given) != 1:
        raise StudyError("study file: give exactly one of a [vehicle] table, an array of "
                         "[[vehicles]] tables, a [grid] vehicles list or a [traffic] table; got "
                         + (" and ".join(given) if given else "none"))
    if "vehicle_groups" in data and "vehicles" not in grid:
        raise StudyError("[vehicle_groups] are only used by [grid] vehicles (name them there)")


def _base_dir(source: str, base_dir: str | os.PathLike[str] | None) -> Path:
    if base_dir is not None and str(base_dir):
        return Path(os.path.abspath(base_dir))
    if source and Path(source).is_file():
        return Path(os.path.abspath(source)).parent
    return Path.cwd()


def _parse_head(st: Mapping[str, Any], source: str) -> dict[str, Any]:
    """``[study]``: name, title, seed, samples."""
    _check_keys("[study]", st, _STUDY_KEYS)
    name = str(st.get("name", Path(source).stem if source else "study"))
    if not name or any(c in name for c in "/\\\0"):
        raise StudyError(f"[study] name must be a non-empty file-name-safe string; "
                         f"got {name!r}")
    if "samples" not in st:
        raise StudyError("[study] samples is required (number of Monte Carlo samples, >= 1)")
    return {"name": name, "title": str(st.get("title", name)),
            "seed": _integer("[study] seed", st.get("seed", 0), minimum=0),
            "samples": _integer("[study] samples", st["samples"], minimum=1)}


def _parse_grid(grid: Mapping[str, Any], check_backends: bool, base: Path) -> dict[str, Any]:
    """``[grid]``: speeds, descriptions (built-in names or coherence fit files), backends."""
    _check_keys("[grid]", grid, _GRID_KEYS)
    for k in _GRID_REQUIRED:
        if k not in grid:
            raise StudyError(f"[grid] {k} is required (a non-empty list)")
    speeds = tuple(_speed(f"[grid] speeds[{i}]", v)
                   for i, v in enumerate(_nonempty_list("[grid] speeds", grid["speeds"])))
    _unique("[grid] speeds", speeds)
    descriptions = tuple(str(v) for v in _nonempty_list("[grid] descriptions",
                                                         grid["descriptions"]))
    for d in descriptions:
        if d in builders.MEASURED_DESCRIPTIONS:
            continue  # checked with [road] measured (_check_measured)
        if is_fit_description(d):
            fit_model(d, {})            # a known model
            continue
        if d not in DESCRIPTIONS and not builders.is_fit_file(d):
            raise StudyError(f"[grid] descriptions: unknown description {d!r}; allowed: "
                             + ", ".join(repr(x) for x in (*DESCRIPTIONS, FIT_DESCRIPTION,
                                                           *builders.MEASURED_DESCRIPTIONS))
                             + ", 'fit:<model>' or a coherence fit file (*.json)")
        try:
            builders.road_coherence(d, base, f"[grid] descriptions {d!r}")
        except ValueError as exc:
            raise StudyError(str(exc)) from None
    _unique("[grid] descriptions", descriptions)
    backends = tuple(str(v) for v in _nonempty_list("[grid] backends", grid["backends"]))
    _unique("[grid] backends", backends)
    if check_backends:
        known = _known_backends()
        for b in backends:
            if b not in known:
                raise StudyError(f"[grid] backends: unknown backend {b!r}; available: "
                                 + ", ".join(repr(x) for x in known))
    return {"speeds": speeds, "descriptions": descriptions, "backends": backends}


def _parse_vehicles(data: Mapping[str, Any]) -> tuple[dict[str, Any], ...]:
    """``[vehicle]`` or ``[[vehicles]]``: factory tables with their placement keys."""
    if "vehicle" in data:
        vehicles: tuple[dict[str, Any], ...] = (dict(_table(data, "vehicle")),)
        labels = ["[vehicle]"]
    else:
        raw = data["vehicles"]
        if (not isinstance(raw, list) or not raw
                or not all(isinstance(v, Mapping) for v in raw)):
            raise StudyError("vehicles must be a non-empty array of tables ([[vehicles]]); "
                             f"got {raw!r}")
        vehicles = tuple(dict(v) for v in raw)
        labels = [f"vehicles[{i}]" for i in range(len(vehicles))]
    for label, tab in zip(labels, vehicles):
        _check_vehicle_table(label, tab)
    return vehicles


def _check_vehicle_table(label: str, tab: Mapping[str, Any]) -> None:
    """A vehicle table: factory ``type`` or ``file``, and valid placement keys."""
    if not isinstance(tab.get("type"), str) and "file" not in tab:
        raise StudyError(f"{label} type is required (the name of a factory function: "
                         + ", ".join(map(repr, builders.VEHICLE_TYPES))
                         + ") or file (a vehicle TOML file)")
    for k in ("lane_offset", "start"):
        v = tab.get(k, 0.0)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise StudyError(f"{label} {k} must be a finite number (m); got {v!r}")
    if tab.get("start", 0.0) < 0:
        raise StudyError(f"{label} start must be >= 0 m (road coordinate of the "
                         f"rearmost wheel at t = 0; with direction = -1 its distance "
                         f"beyond the deck end); got {tab['start']!r}")
    if tab.get("direction", 1) not in (1, -1) or isinstance(tab.get("direction"), bool):
        raise StudyError(f"{label} direction must be 1 (+x) or -1 (-x, an opposing "
                         f"vehicle); got {tab['direction']!r}")


def _check_profiles(vehicles: tuple[dict[str, Any], ...], speeds: tuple[float, ...]) -> None:
    """Every ``speed_profile`` must build from every grid speed (its initial speed)."""
    for i, tab in enumerate(vehicles):
        if "speed_profile" not in tab:
            continue
        label = ("[vehicle]" if len(vehicles) == 1 else f"vehicles[{i}]") + " speed_profile"
        for v in speeds:
            try:
                prof = builders.build_speed_profile(tab["speed_profile"], label, v)
            except ValueError as exc:
                raise StudyError(f"{exc} (at the grid speed {v:g} m/s)") from None
            if not math.isclose(prof.v[0], v, rel_tol=1e-12, abs_tol=1e-12):
                raise StudyError(f"{label} starts at {prof.v[0]:g} m/s, not at the grid speed "
                                 f"{v:g} m/s (a study's profile starts at the task's speed: "
                                 "use type 'constant_acceleration' or 'ramp' without v0)")


def _check_traffic(traffic: Mapping[str, Any], base: Path) -> tuple[dict[str, Any], ...]:
    """Validate ``[traffic]`` (its WIM file too); the tables of its vehicle types."""
    from ..traffic import Traffic, vehicle_table

    try:
        model = Traffic.from_dict(traffic, base, "[traffic]")
    except ValueError as exc:
        raise StudyError(str(exc)) from None
    return tuple(vehicle_table(n) for n in dict.fromkeys(model.vehicles))


def _parse_traffic(data: Mapping[str, Any]) -> dict[str, Any]:
    """``[traffic]``: checked by :meth:`vbi_backends.traffic.Traffic.from_dict` (the
    ``wim`` file is read relative to the study file when the study is built)."""
    if "traffic" not in data:
        return {}
    return dict(_table(data, "traffic"))


def _all_vehicle_tables(fields: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Every vehicle table of a study: the grid's sets, else ``vehicles``."""
    if fields.get("vehicle_sets"):
        return [t for _, tabs in fields["vehicle_sets"] for t in tabs]
    return list(fields["vehicles"])


def _vehicle_entry(name: Any, groups: Mapping[str, Any], i: int) -> tuple[dict[str, Any], ...]:
    """The vehicle tables of one ``[grid] vehicles`` entry (see :func:`_parse_vehicle_grid`)."""
    from ..vehicles import library

    label = f"[grid] vehicles[{i}]"
    if not isinstance(name, str) or not name or "|" in name:
        raise StudyError(f"{label} must be a non-empty name without '|' (a vehicle group, "
                         f"a library vehicle or a vehicle TOML file); got {name!r}")
    if name in groups:
        raw = groups[name]
        if isinstance(raw, Mapping) and "vehicles" in raw and set(raw) == {"vehicles"}:
            raw = raw["vehicles"]
        if (not isinstance(raw, list) or not raw
                or not all(isinstance(t, Mapping) for t in raw)):
            raise StudyError(f"[vehicle_groups.{name}] must be a non-empty array of vehicle "
                             f"tables ([[vehicle_groups.{name}]]); got {raw!r}")
        tables = tuple(dict(t) for t in raw)
        for j, tab in enumerate(tables):
            _check_vehicle_table(f"[vehicle_groups.{name}][{j}]", tab)
        return tables
    if name.endswith(".toml"):
        return ({"file": name},)
    if name in builders.VEHICLE_TYPES and name not in ("load", "moving_force"):
        return ({"type": name},)
    if name in library.available():
        return ({"type": "load", "name_or_path": name},)
    raise StudyError(f"{label}: unknown vehicle {name!r}; allowed: a [vehicle_groups] name "
                     f"({', '.join(map(repr, groups)) or 'none defined'}), a library vehicle ("
                     + ", ".join(map(repr, library.available())) + ") or a *.toml file")


def _parse_vehicle_grid(data: Mapping[str, Any], grid: Mapping[str, Any]) -> dict[str, Any]:
    """``[grid] vehicles`` (with ``[vehicle_groups]``) and ``[grid] lane_offsets``.

    An entry of ``vehicles`` is the name of a ``[vehicle_groups.<name>]`` group (an
    array of vehicle tables, each with its own ``start``, ``lane_offset``,
    ``direction``...), of a vehicle TOML file (``*.toml``, resolved against the study
    file), or of a library vehicle (:func:`vbi_backends.vehicles.library.available`).
    ``lane_offsets`` (m) shift every vehicle of the task laterally.
    """
    raw = _table(data, "grid")
    groups = _table(data, "vehicle_groups")
    sets: list[tuple[str, tuple[dict[str, Any], ...]]] = []
    if "vehicles" in raw:
        names = _nonempty_list("[grid] vehicles", raw["vehicles"])
        _unique("[grid] vehicles", names)
        sets = [(str(n), _vehicle_entry(n, groups, i)) for i, n in enumerate(names)]
        unused = [g for g in groups if g not in names]
        if unused:
            raise StudyError(f"[vehicle_groups.{unused[0]}] is not listed in [grid] vehicles")
    lanes: tuple[float, ...] = ()
    if "lane_offsets" in raw:
        vals = _nonempty_list("[grid] lane_offsets", raw["lane_offsets"])
        for i, v in enumerate(vals):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise StudyError(f"[grid] lane_offsets[{i}] must be a finite number (m); "
                                 f"got {v!r}")
        lanes = tuple(float(v) for v in vals)
        _unique("[grid] lane_offsets", lanes)
    return {"vehicle_sets": tuple(sets), "lane_offsets": lanes,
            "vehicle_groups": {k: v for k, v in groups.items()}}


def is_fit_description(description: str) -> bool:
    """Whether ``description`` is the ``fit`` description (``"fit"`` or ``"fit:<model>"``)."""
    return description == FIT_DESCRIPTION or description.startswith(FIT_DESCRIPTION + ":")


def fit_model(description: str, fit: Mapping[str, Any]) -> str:
    """The closed-form coherence model of a ``fit`` description: ``"fit:<model>"`` names it,
    ``"fit"`` takes ``[fit] model`` (``fit``; default :data:`DEFAULT_FIT_MODEL`).

    Raises
    ------
    StudyError
        A model that :func:`roadsurf.coherence_models` does not list.
    """
    model = (description.partition(":")[2] if ":" in description
             else str(fit.get("model", DEFAULT_FIT_MODEL)))
    if model not in rs.coherence_models():
        where = "[fit] model" if ":" not in description else f"[grid] descriptions {description!r}"
        raise StudyError(f"{where}: unknown coherence model {model!r}; allowed: "
                         + ", ".join(map(repr, rs.coherence_models())))
    return model


def _parse_fit(data: Mapping[str, Any], descriptions: tuple[str, ...]) -> dict[str, Any]:
    """``[fit]``: ``model`` of the ``fit`` description (only with that description)."""
    if "fit" not in data:
        return {}
    fit = dict(_table(data, "fit"))
    _check_keys("[fit]", fit, ("model",))
    if FIT_DESCRIPTION not in descriptions:
        raise StudyError("[fit] is only used by the 'fit' description (list it in "
                         "[grid] descriptions)")
    fit_model(FIT_DESCRIPTION, fit)
    return fit


def tyre_label(tyre: Any) -> str:
    """Text label of a tyre model: ``"point"``, ``"vehicle"`` or ``"<L>x<W>"`` (m, ``%g``)."""
    if isinstance(tyre, str):
        return tyre
    return f"{float(tyre[0]):g}x{float(tyre[1]):g}"


def _parse_tyres(data: Mapping[str, Any]) -> dict[str, Any]:
    """``[grid] tyres``: ``"point"``, ``"vehicle"`` or ``[length, width]`` (m, >= 0)."""
    raw = _table(data, "grid")
    if "tyres" not in raw:
        return {"tyres": ()}
    scen = _table(data, "scenario")
    clash = [k for k in ("tyre_patch", "envelopment") if k in scen]
    if clash:
        raise StudyError(f"[scenario] {clash[0]} and [grid] tyres both set the tyre model; "
                         "give the tyre models in [grid] tyres only")
    out: list[Any] = []
    for i, t in enumerate(_nonempty_list("[grid] tyres", raw["tyres"])):
        if isinstance(t, str) and t in TYRE_NAMES:
            out.append(t)
            continue
        ok = (isinstance(t, list) and len(t) == 2 and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            and v >= 0 for v in t))
        if not ok:
            raise StudyError(f"[grid] tyres[{i}] must be 'point', 'vehicle' or [length, "
                             f"width] in m (finite, >= 0); got {t!r}")
        out.append((float(t[0]), float(t[1])))
    _unique("[grid] tyres", [tyre_label(t) for t in out])
    return {"tyres": tuple(out)}


#: Default numerical error band of the backends per metric (:func:`default_error_band`).
DAF_ERROR_BAND = 0.002
#: ... relative to the reference mean, for metrics without an absolute band.
RELATIVE_ERROR_BAND = 0.002
#: ... for the lift-off count (events).
LIFTOFF_ERROR_BAND = 0.5


def default_error_band(metric: str, reference_mean: float) -> float:
    """The numerical error band of a metric, in its unit: what the backends' discretisation
    alone can change (differences inside it are not called effects).

    ``daf_*``: :data:`DAF_ERROR_BAND` (the deck time-step error is up to 0.0015-0.0017
    in DAF; modal truncation with the static correction <= 0.0015); ``liftoff_count``:
    :data:`LIFTOFF_ERROR_BAND` (one event more or less is a time-step matter); every other
    metric (forces, DLC, RMS accelerations): :data:`RELATIVE_ERROR_BAND` times
    ``|reference_mean|`` (the same relative size as the DAF band on a DAF near 1).
    """
    q = metric.partition("@")[0]
    if q.startswith("daf_"):
        return DAF_ERROR_BAND
    if q == "liftoff_count":
        return LIFTOFF_ERROR_BAND
    return RELATIVE_ERROR_BAND * abs(reference_mean) if math.isfinite(reference_mean) \
        else math.nan


def _metric_numbers(label: str, v: Any) -> dict[str, float]:
    """A ``[summary] error_band`` / ``margins`` table: quantity name -> number >= 0."""
    if not isinstance(v, Mapping):
        raise StudyError(f"{label} must be a table quantity -> number (metric unit); got {v!r}")
    out = {}
    for k, x in v.items():
        if k not in METRICS:
            raise StudyError(f"{label}: unknown quantity {k!r}; allowed: "
                             + ", ".join(repr(m) for m in METRICS))
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not (
                math.isfinite(x) and x >= 0):
            raise StudyError(f"{label} {k} must be a finite number >= 0; got {x!r}")
        out[str(k)] = float(x)
    return out


def _parse_models(data: Mapping[str, Any], grid: Mapping[str, Any],
                  base: Path | None = None) -> dict[str, Any]:
    """``[road]``, ``[bridge]``, the vehicles, ``[[bumps]]`` and ``[scenario]``; a
    ``[road] psd`` file is read into the table (:func:`builders.inline_psd_file`)."""
    road = dict(_table(data, "road"))
    _check_keys("[road]", road, _ROAD_KEYS)
    try:
        road = builders.inline_psd_file(road, base, "[road] psd")
    except ValueError as exc:
        raise StudyError(str(exc)) from None
    _check_road(road)
    bridge = dict(_table(data, "bridge"))
    if "type" not in bridge or not isinstance(bridge["type"], str):
        raise StudyError("[bridge] type is required (the name of a factory function: "
                         + ", ".join(map(repr, builders.BRIDGE_TYPES)) + ")")
    bumps_raw = data.get("bumps", [])
    if not isinstance(bumps_raw, list) or not all(isinstance(b, Mapping) for b in bumps_raw):
        raise StudyError("bumps must be an array of tables ([[bumps]]); "
                         f"got {bumps_raw!r}")
    scenario = dict(_table(data, "scenario"))
    _check_keys("[scenario]", scenario, _SCENARIO_KEYS)
    if "dt" in scenario:
        _positive("[scenario] dt", scenario["dt"])
    traffic = _parse_traffic(data)
    if traffic:
        vehicles: tuple[dict[str, Any], ...] = ()     # the types: _check_traffic
    elif grid["vehicle_sets"]:
        vehicles = grid["vehicle_sets"][0][1]
    else:
        vehicles = _parse_vehicles(data)
    return {"road": road, "bridge": bridge, "vehicles": vehicles, "traffic": traffic,
            "bumps": tuple(dict(b) for b in bumps_raw), "scenario": scenario}


def _parse_outputs(out: Mapping[str, Any]) -> dict[str, Any]:
    """``[outputs]``: quantities, points, time_histories."""
    _check_keys("[outputs]", out, _OUTPUT_KEYS)
    quantities = tuple(str(q) for q in _nonempty_list(
        "[outputs] quantities", out.get("quantities", list(DEFAULT_QUANTITIES))))
    for q in quantities:
        if q not in METRICS:
            raise StudyError(f"[outputs] quantities: unknown quantity {q!r}; allowed: "
                             + ", ".join(repr(x) for x in METRICS))
    _unique("[outputs] quantities", quantities)
    points: list[Any] = []
    for i, p in enumerate(_nonempty_list("[outputs] points", out.get("points", ["midspan"]))):
        if p == "midspan":
            points.append("midspan")
        elif isinstance(p, (int, float)) and not isinstance(p, bool) and math.isfinite(p):
            points.append(float(p))
        else:
            raise StudyError(f"[outputs] points[{i}] must be 'midspan' or an x coordinate "
                             f"in m; got {p!r}")
    _unique("[outputs] points", points)
    time_histories = out.get("time_histories", False)
    if not isinstance(time_histories, bool):
        raise StudyError(f"[outputs] time_histories must be true or false; "
                         f"got {time_histories!r}")
    elements = out.get("elements", [])
    if not isinstance(elements, list) or any(
            isinstance(e, bool) or not isinstance(e, int) for e in elements):
        raise StudyError(f"[outputs] elements must be a list of element tags (integers); "
                         f"got {elements!r}")
    _unique("[outputs] elements", elements)
    if ("element_moment" in quantities) != bool(elements):
        raise StudyError("[outputs] the quantity 'element_moment' and a non-empty list "
                         f"elements go together; got elements = {elements!r}")
    return {"quantities": quantities, "points": tuple(points),
            "time_histories": time_histories, "elements": tuple(elements)}


def _check_elements(fields: Mapping[str, Any]) -> None:
    """``[outputs] elements``: an imported bridge, and the DOF history on coupled-fem."""
    if not fields["elements"]:
        return
    if fields["bridge"].get("type") not in ("opensees", "ospgrillage"):
        raise StudyError(f"[outputs] elements needs an imported bridge ([bridge] type = "
                         f"'opensees' or 'ospgrillage'); got {fields['bridge'].get('type')!r}")
    for b in fields["backends"]:
        if b not in ("coupled-fem", "modal"):
            raise StudyError(f"[outputs] elements needs backends 'coupled-fem' or 'modal' "
                             f"(they keep the bridge state); got {b!r}")
    fem = fields["backend_options"].get("coupled-fem", {})
    if "coupled-fem" in fields["backends"] and fem.get("store_dofs") is not True:
        raise StudyError("[outputs] elements on coupled-fem needs the DOF history: set "
                         "[backend_options.coupled-fem] store_dofs = true")


def _parse_summary(summ: Mapping[str, Any], grid: Mapping[str, Any]) -> dict[str, Any]:
    """``[summary]``: reference description and backend, confidence, percentiles."""
    _check_keys("[summary]", summ, _SUMMARY_KEYS)
    descriptions, backends = grid["descriptions"], grid["backends"]
    default_ref = "isotropic" if "isotropic" in descriptions else descriptions[0]
    reference = str(summ.get("reference", default_ref))
    if reference not in descriptions:
        raise StudyError(f"[summary] reference must be one of the study's descriptions "
                         f"({', '.join(repr(d) for d in descriptions)}); got {reference!r}")
    reference_backend = str(summ.get("reference_backend", backends[0]))
    if reference_backend not in backends:
        raise StudyError(f"[summary] reference_backend must be one of the study's backends "
                         f"({', '.join(repr(b) for b in backends)}); "
                         f"got {reference_backend!r}")
    names = [n for n, _ in grid.get("vehicle_sets", ())]
    reference_vehicle = str(summ.get("reference_vehicle", names[0] if names else ""))
    if reference_vehicle not in (names or [""]):
        raise StudyError(f"[summary] reference_vehicle must be one of [grid] vehicles "
                         f"({', '.join(map(repr, names)) or 'none'}); "
                         f"got {reference_vehicle!r}")
    lanes = grid.get("lane_offsets", ()) or ((0.0,) if names else ())
    reference_lane = summ.get("reference_lane", lanes[0] if lanes else None)
    if lanes and reference_lane not in lanes:
        raise StudyError(f"[summary] reference_lane must be one of [grid] lane_offsets "
                         f"({', '.join(f'{v:g}' for v in lanes)}); got {reference_lane!r}")
    if not lanes and "reference_lane" in summ:
        raise StudyError("[summary] reference_lane needs [grid] lane_offsets")
    confidence = _positive("[summary] confidence", summ.get("confidence", 0.95))
    if not confidence < 1:
        raise StudyError(f"[summary] confidence must be in (0, 1); got {confidence!r}")
    tyre_names = [tyre_label(t) for t in grid.get("tyres", ())]
    reference_tyre = str(summ.get("reference_tyre", tyre_names[0] if tyre_names else ""))
    if reference_tyre not in (tyre_names or [""]):
        raise StudyError(f"[summary] reference_tyre must be one of [grid] tyres "
                         f"({', '.join(map(repr, tyre_names)) or 'none'}); "
                         f"got {reference_tyre!r}")
    percentiles = tuple(float(p) for p in _nonempty_list(
        "[summary] percentiles", summ.get("percentiles", [5, 50, 95])))
    for p in percentiles:
        if not 0 <= p <= 100:
            raise StudyError(f"[summary] percentiles must be in [0, 100]; got {p!r}")
    return {"reference": reference, "reference_backend": reference_backend,
            "confidence": confidence, "percentiles": percentiles,
            "reference_vehicle": reference_vehicle, "reference_tyre": reference_tyre,
            "error_band": _metric_numbers("[summary] error_band", summ.get("error_band", {})),
            "margins": _metric_numbers("[summary] margins", summ.get("margins", {})),
            "reference_lane": None if reference_lane is None else float(reference_lane)}


def _parse_backend_options(bopts: Mapping[str, Any], backends: tuple[str, ...]
                           ) -> dict[str, dict[str, Any]]:
    """``[backend_options.<backend>]`` tables, only for the study's backends."""
    out: dict[str, dict[str, Any]] = {}
    for b, opts in bopts.items():
        if b not in backends:
            raise StudyError(f"[backend_options.{b}]: {b!r} is not one of the study's "
                             f"backends ({', '.join(repr(x) for x in backends)})")
        if not isinstance(opts, Mapping):
            raise StudyError(f"[backend_options.{b}] must be a table; got {opts!r}")
        out[b] = dict(opts)
    return out


def _parse_task(table: Mapping[str, Any]) -> dict[str, Any]:
    """``[task]``: the task function ``module:callable`` and its options."""
    task = dict(table)
    task.setdefault("function", DEFAULT_TASK)
    if not isinstance(task["function"], str) or ":" not in task["function"]:
        raise StudyError(f"[task] function must be 'module:callable'; "
                         f"got {task['function']!r}")
    resolve_callable(task["function"], "[task] function")
    return task
