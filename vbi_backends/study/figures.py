"""The PNG figures of a study's report (``figures/*.png``), drawn from the store's rows.

One builder per figure (:data:`FIGURES`: report key, file name, builder); a builder
returns a :class:`matplotlib.figure.Figure` (no pyplot, no window) or ``None`` when its
figure does not apply to the study (e.g. no DAF metric). :func:`render_figures` draws
them on several processes when it can: drawing is single-threaded Python in
matplotlib (~0.5 s for a 4-panel figure, most of it text layout), and a study's six
figures are independent. The processes are forked (no import, no pickling of
matplotlib objects: each returns its PNG bytes), and only from a process with no
other thread running and more than one core; otherwise the figures are drawn here,
one after the other. The bytes are the same either way (same code, same inputs).
"""

from __future__ import annotations

import io
import math
import multiprocessing
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from ..builders import METRICS
from .definition import Study
from .pool import default_workers

__all__ = ["FIGURES", "figure_cell", "metric_values", "render_figures"]

_FIG_DPI = 110

Rows = Sequence[dict[str, Any]]


def figure_cell(study: Study) -> str:
    """What the figures of a study with vehicle / lane / tyre dimensions show (their
    reference entries, e.g. ``"vehicle h20_44, lane 0 m, tyre vehicle"``); "" without."""
    parts = []
    if study.has_vehicle_grid:
        rl = study.reference_lane if study.lane_offsets else 0.0
        parts.append(f"vehicle {study.reference_vehicle or 'of the study'}, lane {rl:g} m")
    if study.tyres:
        parts.append(f"tyre {study.reference_tyre}")
    return ", ".join(parts)


def _reference_cell(study: Study, rows: Rows, summary: list[dict[str, Any]]
                    ) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """The rows and summary rows of the reference vehicle, lane and tyre (what the
    figures show when the study has those dimensions)."""
    rows, summary = list(rows), list(summary)
    if study.has_vehicle_grid:
        rl = study.reference_lane if study.lane_offsets else 0.0
        rows = [r for r in rows if r.get("vehicle") == study.reference_vehicle
                and r.get("lane") == rl]
        summary = [r for r in summary if r["vehicle"] == study.reference_vehicle
                   and r["lane_offset"] == rl]
    if study.tyres:
        rows = [r for r in rows if r.get("tyre") == study.reference_tyre]
        summary = [r for r in summary if r["tyre"] == study.reference_tyre]
    return rows, summary


# ----------------------------------------------------------------------------
# Drawing helpers
# ----------------------------------------------------------------------------

def metric_values(rows: Rows, metric: str, **where: Any) -> np.ndarray:
    """``metric`` of the finished rows matching ``where`` (e.g. ``speed=25.0,
    backend="modal"``), NaN where a row lacks it; float ndarray (n,)."""
    return np.array([r["metrics"].get(metric, math.nan) for r in rows
                     if r["status"] == "ok" and all(r[k] == v for k, v in where.items())],
                    dtype=float)


#: (marker, line style) per series of a panel whose series may coincide.
_STYLES = (("o", "-"), ("s", "--"), ("^", ":"), ("D", "-."), ("v", (0, (5, 1))))


def _dodge(speeds: Sequence[float], i: int, n: int) -> float:
    """Speed offset (m/s) of series ``i`` of ``n``: 1.5 % of the smallest speed step."""
    steps = np.diff(sorted(speeds))
    step = float(steps.min()) if steps.size else 1.0
    return 0.015 * step * (i - 0.5 * (n - 1))


def _band_plot(ax: Any, speeds: Sequence[float], rows: Rows, metric: str,
               label: str, color: Any, *, style: tuple[str, Any] = ("o", "-"),
               dodge: float = 0.0, **where: Any) -> None:
    lo, med, hi, vs = [], [], [], []
    for v in speeds:
        x = metric_values(rows, metric, speed=v, **where)
        x = x[np.isfinite(x)]
        if x.size:
            q = np.percentile(x, [5, 50, 95])
            lo.append(q[0])
            med.append(q[1])
            hi.append(q[2])
            vs.append(v + dodge)
    if vs:
        ax.fill_between(vs, lo, hi, color=color, alpha=0.18, lw=0)
        ax.plot(vs, med, marker=style[0], linestyle=style[1], color=color, label=label,
                ms=4, mfc="none" if style[0] != "o" else color)


#: Margins of a panel grid, inches: left (tick labels and y label), right, top (axes
#: title and figure title), bottom (x label, and the "shown:" line), between columns and
#: between rows. Fixed margins instead of a layout engine: constrained layout draws
#: every figure twice (~40 % of the drawing time) for the same grid of equal panels.
_MARGINS = {"left": 0.95, "right": 0.2, "top": 0.75, "bottom": 0.75, "wspace": 1.1,
            "hspace": 0.85}


def _grid_fig(n: int, *, width: float = 4.2, height: float = 3.2) -> tuple[Any, list[Any]]:
    """A figure of ``n`` equal panels, at most 3 per row, ``width`` x ``height`` inches
    each (margins included: :data:`_MARGINS`)."""
    from matplotlib.figure import Figure

    ncol = min(n, 3)
    nrow = math.ceil(n / ncol)
    w, h, m = width * ncol, height * nrow, _MARGINS
    fig = Figure(figsize=(w, h))
    # subplots_adjust's wspace / hspace are fractions of the mean axes width / height
    ax_w = (w - m["left"] - m["right"] - (ncol - 1) * m["wspace"]) / ncol
    ax_h = (h - m["top"] - m["bottom"] - (nrow - 1) * m["hspace"]) / nrow
    fig.subplots_adjust(left=m["left"] / w, right=1 - m["right"] / w,
                        bottom=m["bottom"] / h, top=1 - m["top"] / h,
                        wspace=m["wspace"] / ax_w, hspace=m["hspace"] / ax_h)
    axes = [fig.add_subplot(nrow, ncol, i + 1) for i in range(n)]
    return fig, axes


def _colors(n: int) -> list[Any]:
    from matplotlib import colormaps

    cmap = colormaps["tab10"]
    return [cmap(i % 10) for i in range(n)]


def _paired_errorbar(ax: Any, summary: list[dict], metric: str, backend: str,
                     description: str, prefix: str, color: Any, label: str) -> None:
    """Paired difference vs speed with its confidence interval, for one summary cell
    series; ``prefix`` is ``"diff"`` (vs the reference description) or ``"bdiff"``
    (vs the reference backend)."""
    s = [r for r in summary if r["metric"] == metric and r["backend"] == backend
         and r["description"] == description]
    vs = np.array([r["speed"] for r in s])
    mu = np.array([r[f"{prefix}_mean"] for r in s])
    err = np.array([[r[f"{prefix}_mean"] - r[f"{prefix}_low"] for r in s],
                    [r[f"{prefix}_high"] - r[f"{prefix}_mean"] for r in s]])
    ax.errorbar(vs, mu, yerr=err, fmt="o-", color=color, capsize=3, ms=4, label=label)


def _paired_axes(ax: Any, title: str, metric: str) -> None:
    """Zero line, labels, grid and legend of a paired-difference panel."""
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set(title=title, xlabel="speed (m/s)", ylabel=f"paired difference of {metric}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)


def _band_axes(ax: Any, title: str, ylabel: str) -> None:
    """Title, labels, grid and legend of a band-vs-speed panel."""
    ax.set(title=title, xlabel="speed (m/s)", ylabel=ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)


def _daf_metric(study: Study) -> str | None:
    """The DAF metric the figures show (the study's first), or None."""
    return next((n for n in study.metric_names if n.startswith("daf_")), None)


# ----------------------------------------------------------------------------
# One builder per figure: (study, rows, summary) -> Figure or None
# ----------------------------------------------------------------------------

def _daf_descriptions(study: Study, rows: Rows, summary: list[dict[str, Any]]) -> Any:
    """DAF vs speed, one panel per backend, a band per road description."""
    if (m := _daf_metric(study)) is None:
        return None
    fig, axes = _grid_fig(len(study.backends))
    cols = _colors(len(study.descriptions))
    for ax, b in zip(axes, study.backends):
        for d, c in zip(study.descriptions, cols):
            _band_plot(ax, list(study.speeds), rows, m, d, c, backend=b, description=d)
        _band_axes(ax, f"backend: {b}", m)
    fig.suptitle(f"{m}: median and 5-95 % band per road description")
    return fig


def _daf_backends(study: Study, rows: Rows, summary: list[dict[str, Any]]) -> Any:
    """DAF vs speed, one panel per description, a band per backend."""
    if (m := _daf_metric(study)) is None:
        return None
    speeds = list(study.speeds)
    fig, axes = _grid_fig(len(study.descriptions))
    cols = _colors(len(study.backends))
    for ax, d in zip(axes, study.descriptions):
        # backends that agree (modal vs coupled-fem) would hide each other's line:
        # own marker and line style each, dodged along the speed axis
        for i, (b, c) in enumerate(zip(study.backends, cols)):
            _band_plot(ax, speeds, rows, m, b, c, backend=b, description=d,
                       style=_STYLES[i % len(_STYLES)],
                       dodge=_dodge(speeds, i, len(study.backends)))
        _band_axes(ax, f"road: {d}", m)
    fig.suptitle(f"{m}: median and 5-95 % band per backend")
    return fig


def _histograms(study: Study, rows: Rows, summary: list[dict[str, Any]]) -> Any:
    """DAF histograms at the highest speed, one panel per backend."""
    if (m := _daf_metric(study)) is None:
        return None
    v = max(study.speeds)
    fig, axes = _grid_fig(len(study.backends))
    cols = _colors(len(study.descriptions))
    for ax, b in zip(axes, study.backends):
        allx = metric_values(rows, m, speed=v, backend=b)
        allx = allx[np.isfinite(allx)]
        if allx.size:
            lo, hi = float(allx.min()), float(allx.max())
            edges = np.linspace(lo, hi if hi > lo else lo + 1e-9, 16)
            for d, c in zip(study.descriptions, cols):
                x = metric_values(rows, m, speed=v, backend=b, description=d)
                ax.hist(x[np.isfinite(x)], bins=edges, histtype="step", color=c, label=d,
                        lw=1.5)
        ax.set(title=f"backend: {b}, {v:g} m/s", xlabel=m, ylabel="count")
        ax.legend(fontsize=8)
    return fig


def _paired_panels(study: Study, summary: list[dict[str, Any]], metric: str | None,
                   across: str) -> Any:
    """Paired differences of ``metric`` against the reference of ``across``, or None.

    ``across = "description"``: one panel per backend, a series per other road description
    (summary columns ``diff_*``); ``"backend"``: one panel per road description, a series
    per other backend (``bdiff_*``).
    """
    if across == "description":
        series, panels, ref, prefix, where = (study.descriptions, study.backends,
                                              study.reference, "diff", "backend")
    else:
        series, panels, ref, prefix, where = (study.backends, study.descriptions,
                                              study.reference_backend, "bdiff", "road")
    if metric is None or not [s for s in series if s != ref]:
        return None
    fig, axes = _grid_fig(len(panels))
    cols = _colors(len(series))
    for ax, p in zip(axes, panels):
        for s, c in zip(series, cols):
            if s != ref:
                b, d = (p, s) if across == "description" else (s, p)
                _paired_errorbar(ax, summary, metric, b, d, prefix, c, f"{s} - {ref}")
        _paired_axes(ax, f"{where}: {p}", metric)
    return fig


def _paired(study: Study, rows: Rows, summary: list[dict[str, Any]]) -> Any:
    """Paired differences against the reference description, one panel per backend."""
    fig = _paired_panels(study, summary, _daf_metric(study), "description")
    if fig is not None:
        fig.suptitle(f"paired difference vs '{study.reference}' with "
                     f"{study.confidence:.0%} confidence interval")
    return fig


def _backends_paired(study: Study, rows: Rows, summary: list[dict[str, Any]]) -> Any:
    """Model fidelity: paired differences against the reference backend, one panel per
    road description."""
    fig = _paired_panels(study, summary, _daf_metric(study), "backend")
    if fig is not None:
        fig.suptitle(f"model fidelity: paired difference vs backend "
                     f"'{study.reference_backend}' with {study.confidence:.0%} confidence "
                     "interval")
    return fig


def _comfort(study: Study, rows: Rows, summary: list[dict[str, Any]]) -> Any:
    """Body acceleration RMS vs speed, one panel per comfort metric and backend."""
    comfort = [n for n in ("body_acc_rms_wk", "body_acc_rms") if n in study.metric_names]
    if not comfort:
        return None
    panels = [(m, b) for m in comfort for b in study.backends]
    fig, axes = _grid_fig(len(panels))
    cols = _colors(len(study.descriptions))
    for ax, (m, b) in zip(axes, panels):
        for d, c in zip(study.descriptions, cols):
            _band_plot(ax, list(study.speeds), rows, m, d, c, backend=b, description=d)
        _band_axes(ax, f"{m}, backend: {b}", f"{m} ({METRICS[m][0]})")
    fig.suptitle("vehicle comfort: body acceleration RMS (median, 5-95 % band)")
    return fig


Builder = Callable[[Study, Rows, list[dict[str, Any]]], Any]

#: The figures of a study's report: (report key, file name under ``figures/``, builder).
FIGURES: tuple[tuple[str, str, Builder], ...] = (
    ("fig_daf_descriptions", "daf_vs_speed_descriptions.png", _daf_descriptions),
    ("fig_daf_backends", "daf_vs_speed_backends.png", _daf_backends),
    ("fig_histograms", "daf_histograms.png", _histograms),
    ("fig_paired", "paired_differences.png", _paired),
    ("fig_backends_paired", "backend_differences.png", _backends_paired),
    ("fig_comfort", "comfort.png", _comfort),
)


# ----------------------------------------------------------------------------
# Rendering
# ----------------------------------------------------------------------------

def _render(i: int, study: Study, rows: Rows, summary: list[dict[str, Any]],
            shown: str) -> bytes | None:
    """PNG bytes of figure ``FIGURES[i]``, or None if it does not apply."""
    fig = FIGURES[i][2](study, rows, summary)
    if fig is None:
        return None
    if shown:                   # the grid cell these panels show, under them
        fig.supxlabel(f"shown: {shown} (the study's reference entries)", fontsize=8)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=_FIG_DPI)
    return buf.getvalue()


def _processes(n: int, requested: int | None = None) -> int:
    """How many processes draw ``n`` figures: 1 unless this process can fork safely
    (``fork`` available, no other thread running); then ``requested``, by default one per
    figure up to the cores."""
    if n < 2 or "fork" not in multiprocessing.get_all_start_methods():
        return 1
    if threading.active_count() > 1:    # fork would copy locks held by other threads
        return 1
    if requested is not None:
        return max(1, min(n, int(requested)))
    return max(1, min(n, default_workers()))


def render_figures(study: Study, rows: Rows, summary: list[dict[str, Any]], *,
                   processes: int | None = None) -> list[tuple[str, str, bytes]]:
    """Draw the study's figures (module docstring).

    Parameters
    ----------
    study : Study
    rows : sequence of dict
        The store's rows with their task fields
        (:func:`~vbi_backends.study.summary.with_task_fields`).
    summary : list of dict
        The summary rows (:func:`~vbi_backends.study.summary.summarize`, as dicts).
    processes : int, optional
        Processes drawing at once (default: one per figure up to the cores); 1, or a
        process that cannot fork safely (module docstring), draws here.

    Returns
    -------
    list of (str, str, bytes)
        ``(report key, file name, PNG bytes)`` of each figure that applies, in the
        order of :data:`FIGURES`.
    """
    rows, summary = _reference_cell(study, rows, summary)
    shown = figure_cell(study)
    idx = range(len(FIGURES))
    nproc = _processes(len(FIGURES), processes)
    pngs: list[bytes | None] | None = None
    if nproc > 1:
        import matplotlib.figure  # noqa: F401  (imported once here, not in every child)

        try:
            # the largest figure first (comfort: a panel per metric and backend), so
            # that the last one to finish is a small one
            order = sorted(idx, key=lambda i: FIGURES[i][2] is not _comfort)
            with ProcessPoolExecutor(nproc, mp_context=multiprocessing.get_context("fork")
                                     ) as ex:
                futs = {i: ex.submit(_render, i, study, rows, summary, shown) for i in order}
                pngs = [futs[i].result() for i in idx]
        except (OSError, RuntimeError):   # cannot fork here (or a child died): draw here
            pngs = None
    if pngs is None:
        pngs = [_render(i, study, rows, summary, shown) for i in idx]
    return [(key, name, png) for (key, name, _), png in zip(FIGURES, pngs)
            if png is not None]
