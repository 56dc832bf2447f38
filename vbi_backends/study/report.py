"""Outputs of a study: ``metrics.csv``, ``summary.csv``, ``failures.csv``, ``report.md``, figures.

Everything is generated from the store (never from the in-memory results of a
run), so a resumed study writes exactly the same files as an uninterrupted one.
Figures use :class:`matplotlib.figure.Figure` directly (no pyplot, no window).

The user's files are never lost: the store keeps the SHA-256 of every output
as it was written (table ``outputs``). An output is rewritten only when its
content changes, and only if the file on disk is still the one the study
wrote (or is absent). A file edited since (or one the study did not write,
e.g. the user's own ``report.md`` in that folder) is kept, and the new
content goes to ``<name>.new<suffix>`` beside it (``report.new.md``,
``figures/comfort.new.png``); ``overwrite=True`` (``vbi study --overwrite``)
replaces it instead. The ``.new`` files are always rewritten.
"""

from __future__ import annotations

import hashlib
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..builders import METRICS
from .definition import Study, metric_name
from .figures import metric_values, render_figures
from .store import StudyStore, file_sha256
from .summary import csv_text, metrics_table, summarize, with_task_fields

__all__ = ["OutputWriter", "write_outputs"]

class OutputWriter:
    """Write a study's output files without ever losing a user's edits.

    Parameters
    ----------
    store : StudyStore
        Keeps the SHA-256 of what was written (table ``outputs``).
    folder : path-like
        The output folder.
    overwrite : bool
        Replace edited files instead of writing ``<name>.new<suffix>``.

    Attributes
    ----------
    kept : list of (Path, Path)
        ``(edited file kept, where its new content went)`` for this writer.
    """

    def __init__(self, store: StudyStore, folder: str | os.PathLike[str], *,
                 overwrite: bool = False) -> None:
        self.store, self.folder, self.overwrite = store, Path(folder), overwrite
        self.kept: list[tuple[Path, Path]] = []

    def _edited(self, rel: str, target: Path) -> bool:
        """Whether ``target`` exists and is not what this study last wrote there."""
        return target.exists() and file_sha256(target) != self.store.output_hash(rel)

    def put(self, rel: str, data: bytes) -> Path:
        """Write ``data`` to ``folder/rel`` (atomically); return the path written.

        Unchanged content is not rewritten. An edited file is kept and ``data``
        goes to ``<stem>.new<suffix>`` unless ``overwrite``.
        """
        from roadsurf.paths import atomic_path

        target = self.folder / rel
        digest = hashlib.sha256(data).hexdigest()
        dest = target
        if target.exists() and file_sha256(target) == digest:
            self.store.set_output_hash(rel, digest)     # same bytes: nothing to write
            return target
        if not self.overwrite and self._edited(rel, target):
            dest = target.with_name(f"{target.stem}.new{target.suffix}")
            self.kept.append((target, dest))
        dest.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(dest) as tmp:
            tmp.write_bytes(data)
        if dest == target:
            self.store.set_output_hash(rel, digest)
        return dest

    def remove(self, rel: str) -> None:
        """Delete an output that no longer applies, unless it was edited since."""
        target = self.folder / rel
        if target.exists() and (self.overwrite or not self._edited(rel, target)):
            target.unlink()
        self.store.set_output_hash(rel, None)


def write_outputs(study: Study, store: StudyStore, folder: str | os.PathLike[str], *,
                  figures: bool = True, overwrite: bool = False) -> dict[str, Path]:
    """Write the tables, figures and Markdown report of ``study`` into ``folder``.

    ``figures=False`` skips the PNG figures (the report then has tables only).
    Files edited since the study wrote them are kept (see the module docstring
    and :class:`OutputWriter`); ``overwrite=True`` replaces them.

    Returns
    -------
    dict of str to Path
        ``metrics``, ``summary``, ``report``, ``failures`` (only if a task failed)
        and one entry per figure: the files written (a ``.new`` name when the
        original was kept); ``kept:<name>`` entries name the edited files kept.
    """
    folder = Path(folder)
    w = OutputWriter(store, folder, overwrite=overwrite)
    rows = with_task_fields(study, store.rows(study.tasks()))
    out: dict[str, Path] = {}
    out["metrics"] = w.put("metrics.csv", csv_text(*metrics_table(study, rows)).encode())
    sh, sb = summarize(study, rows)
    out["summary"] = w.put("summary.csv", csv_text(sh, sb).encode())
    failed = [r for r in rows if r["status"] != "ok"]
    if failed:
        table = [[r["sample"], r["speed"], r["description"], r["backend"],
                  (r["error"] or "").split("\n", 1)[0]] for r in failed]
        out["failures"] = w.put("failures.csv", csv_text(
            ["sample", "speed", "description", "backend", "error"], table).encode())
    else:
        w.remove("failures.csv")
    summary = [dict(zip(sh, r)) for r in sb]
    if figures:
        for key, name, png in render_figures(study, rows, summary):
            out[key] = w.put(f"figures/{name}", png)
    report = _report_text(study, rows, summary, out, folder)
    out["report"] = w.put("report.md", report.encode("utf-8"))
    for target, _ in w.kept:
        out[f"kept:{target.relative_to(folder).as_posix()}"] = target
    return out


# ----------------------------------------------------------------------------
# Figures
# ----------------------------------------------------------------------------

# ----------------------------------------------------------------------------
# Markdown
# ----------------------------------------------------------------------------

def _g(v: Any, digits: int = 4) -> str:
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.{digits}g}"
    return str(v)


def _report_text(study: Study, rows: Sequence[dict[str, Any]], summary: list[dict[str, Any]],
                 out: dict[str, Path], folder: Path) -> str:
    """The Markdown report (figures linked relative to ``folder``)."""
    n_ok = sum(r["status"] == "ok" for r in rows)
    n_failed = sum(r["status"] != "ok" for r in rows)
    missing = study.n_tasks - len(rows)
    lines = [f"# {study.title}", ""]
    lines += [
        f"Study `{study.name}`: {study.grid_text()}; {n_ok} finished, {n_failed} failed"
        + (f", {missing} not run yet" if missing else "") + ".",
        "",
        f"- study seed: {study.seed} (sample i uses `SeedSequence({study.seed}, "
        "spawn_key=(i,))` for every speed, description and backend: paired comparisons)",
        f"- speeds (m/s): {', '.join(f'{v:g}' for v in study.speeds)}",
        f"- road descriptions: {', '.join(study.descriptions)} "
        f"(reference: `{study.reference}`)",
        f"- backends: {', '.join(study.backends)}",
        *([f"- tyre models: {', '.join(study.tyre_axis)} (reference: "
           f"`{study.reference_tyre}`; one road per sample for every tyre model)"]
          if study.tyres else []),
        f"- road: {_kv(study.road)}",
        f"- bridge: {_kv(study.bridge)}",
        *_vehicle_lines(study),
    ]
    if study.bumps:
        lines.append(f"- bumps: {'; '.join(_kv(b) for b in study.bumps)}")
    lines += ["", "Tables: `metrics.csv` (one row per task), `summary.csv` (statistics per "
              "speed x description x backend" + (" x vehicle x lane" if study.has_vehicle_grid
                                                  else "")
              + (" x tyre" if study.tyres else "") + " x metric, with the verdict columns).",
              ""]
    key = [n for n in study.metric_names if n.startswith("daf_")][:2]
    key += [n for n in ("body_acc_rms_wk", "max_contact_force") if n in study.metric_names]
    for m in key:
        lines += _metric_section(study, summary, m)
    lines += _code_allowance_lines(study, rows)
    figs = [(k, p) for k, p in out.items() if k.startswith("fig_")]
    if figs:
        lines += ["## Figures", ""]
        titles = {"fig_daf_descriptions": "DAF vs speed per road description",
                  "fig_daf_backends": "DAF vs speed per backend",
                  "fig_histograms": "DAF histograms at the highest speed",
                  "fig_paired": "Paired differences against the reference description",
                  "fig_backends_paired": "Model fidelity: paired differences against the "
                                         "reference backend",
                  "fig_comfort": "Vehicle comfort"}
        for k, p in figs:
            lines += [f"### {titles.get(k, k)}", "",
                      f"![{titles.get(k, k)}]({p.relative_to(folder).as_posix()})", ""]
    if n_failed:
        lines += ["## Failed tasks", "", "Rerun the same command to retry them. First line of "
                  "each error (full tracebacks: `vbi study -o DIR --show-failures`, or "
                  "`study.sqlite`, table `tasks`, column `error`):", ""]
        for r in rows:
            if r["status"] != "ok":
                first = (r["error"] or "").split("\n", 1)[0]
                lines.append(f"- sample {r['sample']}, {r['speed']:g} m/s, {r['description']}, "
                             f"{r['backend']}: `{first}`")
        lines.append("")
    return "\n".join(lines)


def metric_title(name: str) -> str:
    """A report section title: the metric column name and its unit, e.g.
    ``"max_contact_force (N)"``, ``"daf_deflection@12.5m (-, dimensionless)"``."""
    unit = METRICS[name.partition("@")[0]][0]
    return f"{name} ({'-, dimensionless' if unit == '-' else unit})"


def _blocks(study: Study) -> list[tuple[str, str, str]]:
    """The paired-difference blocks of a metric table: (prefix, column title, summary
    field compared with the reference)."""
    rl = study.reference_lane if study.lane_offsets else 0.0
    out = [("diff", f"- {study.reference}", "description"),
           ("bdiff", f"- {study.reference_backend}", "backend")]
    if study.has_vehicle_grid:
        out += [("vdiff", f"- {study.reference_vehicle}", "vehicle"),
                ("ldiff", f"- {rl:g} m", "lane_offset")]
    if study.tyres:
        out.append(("tdiff", f"- tyre {study.reference_tyre}", "tyre"))
    return out


def _reference_value(study: Study, field: str) -> Any:
    return {"description": study.reference, "backend": study.reference_backend,
            "vehicle": study.reference_vehicle,
            "lane_offset": study.reference_lane if study.lane_offsets else 0.0,
            "tyre": study.reference_tyre}[field]


def _metric_section(study: Study, summary: list[dict[str, Any]], m: str) -> list[str]:
    """The report section of metric ``m``: statistics, paired differences and verdicts."""
    pct = [f"p{p:g}" for p in study.percentiles]
    grid, blocks = study.has_vehicle_grid, _blocks(study)
    dims = ["speed (m/s)", "description", "backend", *(["vehicle", "lane (m)"] if grid else []),
            *(["tyre"] if study.tyres else [])]
    head = [*dims, "n", "mean", "std", *pct]
    for _, title, _ in blocks:
        head += [title, "CI", "verdict (band)"]
    lines = [f"## {metric_title(m)}", "",
             "Mean, standard deviation, percentiles, and the paired differences against "
             + ", ".join(f"`{_reference_value(study, f)}`" for _, _, f in blocks)
             + f" with their {study.confidence:.0%} confidence intervals. Verdict: "
             "`different` = the interval lies outside the numerical error band of the "
             "backends (band in brackets, the metric's unit), `equivalent` = TOST "
             f"at alpha = {1 - study.confidence:.2g} within the margin (default: the band), "
             "`within error band` = the interval excludes zero but not the band.", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in summary:
        if r["metric"] != m:
            continue
        cells = [f"{r['speed']:g}", r["description"], r["backend"]]
        if grid:
            cells += [r["vehicle"], f"{r['lane_offset']:g}"]
        if study.tyres:
            cells.append(r["tyre"])
        cells += [str(r["n"]), _g(r["mean"]), _g(r["std"]), *(_g(r[p]) for p in pct)]
        for prefix, _, f in blocks:
            same = r[f] == _reference_value(study, f)
            d, ci = _diff(r, prefix, same)
            cells += [d, ci, "" if same else f"{r[f'{prefix}_verdict']} "
                      f"(+-{_g(r[f'{prefix}_band'], 2)})"]
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    return lines


def _vehicle_lines(study: Study) -> list[str]:
    """The report's vehicle lines: the study's vehicles, or the grid's vehicle entries
    and lane offsets."""
    if study.traffic:
        return [f"- random traffic (`[traffic]`, drawn per sample from SeedSequence("
                f"{study.seed}, spawn_key=(i, 1)), shared by every task of the sample): "
                f"{_kv(study.traffic)}"]
    if not study.has_vehicle_grid:
        return [f"- vehicle {i}: {_kv(v)}" if len(study.vehicles) > 1 else f"- vehicle: {_kv(v)}"
                for i, v in enumerate(study.vehicles)]
    out = [f"- vehicle `{name}`: " + "; ".join(_kv(t) for t in tabs)
           for name, tabs in study.vehicle_sets] if study.vehicle_sets else [
        f"- vehicle: {'; '.join(_kv(t) for t in study.vehicles)}"]
    if study.lane_offsets:
        out.append(f"- lane offsets (m, added to every vehicle's): "
                   f"{', '.join(f'{v:g}' for v in study.lane_offsets)}")
    out.append("- one road per sample for every vehicle and lane: generated for the union "
               "of all their wheel paths (paired differences across vehicles and lanes); "
               "figures show the reference vehicle and lane")
    return out


def study_span(study: Study) -> float:
    """The span used for the code allowances, m: the longest span of a beam-like bridge
    (``spans``), else the deck length (:attr:`Bridge.length`)."""
    from .plan import study_bridge

    br = study_bridge(study)
    spans = np.atleast_1d(np.asarray(getattr(br, "spans", ()), dtype=float))
    return float(spans.max()) if spans.size else float(br.length)


def _joint_distance(study: Study, point: Any, length: float) -> float:
    """Distance of an output section from the nearest deck end, m (expansion joints
    assumed at both deck ends; ``"midspan"`` is the deck's middle)."""
    x = 0.5 * length if point == "midspan" else float(point)
    return max(0.0, min(x, length - x))


def _code_allowance_lines(study: Study, rows: Sequence[dict[str, Any]]) -> list[str]:
    """The report section: code dynamic allowances next to the simulated DAFs.

    The factors are :func:`vbi_backends.codes.code_allowances` at the span of
    :func:`study_span` (AASHTO LRFD IM 33 / 15 / 75 %, AASHTO Standard
    ``1 + 50 / (L + 125)`` with ``L`` in ft, EN 1991-2 Annex B ``phi_fat``) and, per DAF
    column, EN 1991-2 4.6.1(6) ``dphi_fat = 1.30 (1 - D / 26) >= 1`` at the distance
    ``D`` of the output section from the nearest deck end. For every speed x description
    x backend the table gives the simulated mean, 95 % quantile and maximum and the share
    of samples whose DAF exceeds each code factor. Empty when the study has no DAF column.
    """
    from .. import codes
    from .plan import study_bridge

    daf_cols = [(q, p) for q in study.quantities if q.startswith("daf_") for p in study.points]
    if not daf_cols:
        return []
    span = study_span(study)
    length = float(study_bridge(study).length)
    allow = codes.code_allowances(span)
    lines = ["## Code dynamic allowances", "",
             f"Factors on the static load effect (`1 + IM`) at the span L = {span:g} m "
             "(`vbi_backends.codes`, values and sources in `docs/outputs.md`; the Eurocode "
             "load models include their dynamic amplification, so only its explicit "
             "fatigue factors are listed). `share > x` columns: share of the samples "
             "whose simulated DAF exceeds the factor x.", "",
             "| code allowance | factor |", "|---|---|"]
    lines += [f"| {k} | {v:.4f} |" for k, v in allow.items()]
    lines.append("")
    for q, p in daf_cols:
        name = metric_name(q, p)
        d = _joint_distance(study, p, length)
        col = dict(allow)
        col[f"EN 1991-2 4.6.1(6) dphi_fat, D = {d:g} m"] = codes.eurocode_joint_factor(d)
        facs = list(col.values())
        lines += [f"### {name} against the code allowances", "",
                  f"dphi_fat: D = {d:g} m from the nearest deck end (joints assumed at both "
                  "ends).", "",
                  "| speed (m/s) | description | backend | n | mean | p95 | max | "
                  + " | ".join(f"share > {k} ({f:.4f})" for k, f in col.items()) + " |",
                  "|" + "---|" * (7 + len(facs))]
        for where in _grid_cells(study):
            x = metric_values(rows, name, **where)
            x = x[np.isfinite(x)]
            if not x.size:
                continue
            label = f"{where['description']} | {where['backend']}"
            if "vehicle" in where:
                label += f" ({where['vehicle'] or 'vehicle'}, lane {where['lane']:g} m)"
            if "tyre" in where:
                label += f" (tyre {where['tyre']})"
            lines.append(f"| {where['speed']:g} | {label} | {x.size} | {_g(float(x.mean()))} | "
                         f"{_g(float(np.quantile(x, 0.95)))} | {_g(float(x.max()))} | "
                         + " | ".join(f"{np.mean(x > f):.0%}" for f in facs) + " |")
        lines.append("")
    return lines


def _grid_cells(study: Study) -> list[dict[str, Any]]:
    """Row filters of every grid cell (speed, description, backend[, vehicle, lane][,
    tyre])."""
    out = []
    for v in study.speeds:
        for d in study.descriptions:
            for b in study.backends:
                if not study.has_vehicle_grid:
                    out.append({"speed": v, "description": d, "backend": b})
                    continue
                out += [{"speed": v, "description": d, "backend": b, "vehicle": veh,
                         "lane": lane} for veh in study.vehicle_axis for lane in study.lane_axis]
    if study.tyres:
        out = [{**c, "tyre": t} for c in out for t in study.tyre_axis]
    return out


def _diff(r: dict[str, Any], prefix: str, is_reference: bool) -> tuple[str, str]:
    if is_reference:
        return "", ""
    lo, hi = r[f"{prefix}_low"], r[f"{prefix}_high"]
    ci = "" if math.isnan(lo) else f"[{_g(lo)}, {_g(hi)}]"
    return _g(r[f"{prefix}_mean"]), ci


def _kv(d: dict[str, Any]) -> str:
    return ", ".join(f"{k}={v!r}" for k, v in d.items())
