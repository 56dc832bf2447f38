"""Tables of a study: the tidy metrics table and the summary statistics.

``metrics.csv`` has one row per task of the grid, in grid order (sample,
speed, description, backend): ``sample, speed, description, backend, status``
and one column per metric. Floats are written with :func:`repr` (shortest
round-trip form), so the file is bit-exact: the same study gives the same file
whatever the executor.

The summary has one row per ``speed x description x backend x metric`` over the
successful samples: ``n``, ``mean``, ``std`` (``ddof=1``), the requested
percentiles (numpy's default linear interpolation), and the *paired* difference
against the reference description at the same speed, backend and sample:
``d_i = x_i - x_ref,i`` over the samples where both tasks succeeded, with its
mean, standard deviation and the Student-t confidence interval
``mean(d) +- t_{(1+c)/2, m-1} std(d) / sqrt(m)``; and likewise the paired
difference against the reference BACKEND at the same speed, description and
sample (columns ``reference_backend, n_pairs_backend, bdiff_*``).

With ``[grid] vehicles`` / ``lane_offsets`` both tables get the columns ``vehicle``
and ``lane_offset`` after ``backend`` (a study without them keeps the old columns
exactly), the summary has one row per ``speed x description x backend x vehicle x
lane x metric``, and the paired differences are also taken against the reference
vehicle entry at the same speed, description, backend, lane and sample (columns
``reference_vehicle, n_pairs_vehicle, vdiff_*``) and against the reference lane
offset at the same speed, description, backend, vehicle and sample (``reference_lane,
n_pairs_lane, ldiff_*``): every task of a sample runs on the same road (generated for
the union of the wheel paths, :func:`vbi_backends.study.plan.road_paths`).

With ``[grid] tyres`` both tables get the column ``tyre`` (its label,
:func:`~vbi_backends.study.definition.tyre_label`) after the grid columns, and the
paired differences are also taken against the reference tyre model at the same speed,
description, backend, vehicle, lane and sample (``reference_tyre, n_pairs_tyre,
tdiff_*``): every tyre model of a sample reads the same road.

Verdicts. After the statistics, every paired difference (prefix ``diff``, ``bdiff``,
and ``vdiff``, ``ldiff``, ``tdiff`` with those dimensions) gets four columns:
``<prefix>_band`` the numerical error band of the backends for the metric
(``[summary] error_band``, default :func:`~vbi_backends.study.definition.default_error_band`
of the reference's mean), ``<prefix>_margin`` the equivalence margin (``[summary]
margins``, default the band), ``<prefix>_tost_p`` the p-value of the TOST equivalence
test (two one-sided Student-t tests of ``mean(d) <= -margin`` and ``mean(d) >= margin``,
the larger p) and ``<prefix>_verdict`` (:func:`verdict`): ``"different"`` when the
confidence interval lies entirely outside ``+-band`` (an effect larger than the
numerical error), ``"equivalent"`` when TOST rejects non-equivalence at ``alpha = 1 -
confidence``, ``"within error band"`` when the interval excludes zero but not the band,
else ``"inconclusive"`` (``"n/a"`` below two pairs).
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .definition import Study, default_error_band

__all__ = ["PairedDifference", "csv_text", "metrics_table", "paired_difference", "read_metrics",
           "summarize", "tost_p", "verdict", "with_task_fields", "write_csv"]

#: The verdicts of a paired difference (:func:`verdict`).
VERDICTS = ("different", "equivalent", "within error band", "inconclusive", "n/a")


@dataclass(frozen=True)
class PairedDifference:
    """Paired difference ``x - y`` statistics.

    Attributes
    ----------
    n : int
        Number of pairs with both values finite.
    mean, std : float
        Mean and standard deviation (``ddof=1``) of ``d = x - y``.
    low, high : float
        Confidence interval of the mean difference (Student t, ``n - 1`` dof);
        NaN when ``n < 2``.
    """

    n: int
    mean: float
    std: float
    low: float
    high: float


def paired_difference(x: Any, y: Any, confidence: float = 0.95) -> PairedDifference:
    """Mean paired difference of ``x - y`` with its Student-t confidence interval.

    Parameters
    ----------
    x, y : array_like, shape (n,)
        Paired samples (same sample index = same random road). Pairs where
        either value is NaN are dropped.
    confidence : float
        Two-sided confidence level, 0 < confidence < 1.
    """
    from scipy import stats

    if not 0 < confidence < 1:
        raise ValueError(f"confidence must be in (0, 1); got {confidence!r}")
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.shape != y.shape or x.ndim != 1:
        raise ValueError(f"x and y must be 1-D arrays of the same length; got shapes "
                         f"{x.shape} and {y.shape}")
    d = (x - y)[np.isfinite(x) & np.isfinite(y)]
    n = int(d.size)
    if n == 0:
        return PairedDifference(0, math.nan, math.nan, math.nan, math.nan)
    mean = float(np.mean(d))
    if n < 2:
        return PairedDifference(1, mean, math.nan, math.nan, math.nan)
    std = float(np.std(d, ddof=1))
    half = float(stats.t.ppf(0.5 + confidence / 2, n - 1)) * std / math.sqrt(n)
    return PairedDifference(n, mean, std, mean - half, mean + half)


def tost_p(p: PairedDifference, margin: float) -> float:
    """p-value of the TOST equivalence test of a paired difference at ``+-margin``.

    Two one-sided Student-t tests (``n - 1`` dof) of H0: ``mean(d) <= -margin`` and
    H0: ``mean(d) >= margin``; the larger of their p-values (equivalence is shown at
    level ``alpha`` when it is below ``alpha``). NaN below two pairs; with ``std = 0``,
    0 inside the margin and 1 outside.
    """
    from scipy import stats

    if p.n < 2 or not math.isfinite(p.std) or not math.isfinite(margin):
        return math.nan
    se = p.std / math.sqrt(p.n)
    if se == 0:
        return 0.0 if abs(p.mean) < margin else 1.0
    lower = float(stats.t.sf((p.mean + margin) / se, p.n - 1))
    upper = float(stats.t.cdf((p.mean - margin) / se, p.n - 1))
    return max(lower, upper)


def verdict(p: PairedDifference, band: float, margin: float, confidence: float) -> str:
    """What a paired difference shows (module docstring): ``"different"`` (the interval
    is outside ``+-band``), ``"equivalent"`` (TOST p < ``1 - confidence`` at ``margin``),
    ``"within error band"`` (the interval excludes 0 only), ``"inconclusive"`` or
    ``"n/a"`` (fewer than two pairs)."""
    if p.n < 2 or not (math.isfinite(p.low) and math.isfinite(p.high)):
        return "n/a"
    if math.isfinite(band) and (p.low > band or p.high < -band):
        return "different"
    tp = tost_p(p, margin)
    if math.isfinite(tp) and tp < 1.0 - confidence:
        return "equivalent"
    if p.low > 0 or p.high < 0:
        return "within error band"
    return "inconclusive"


def with_task_fields(study: Study, rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """The store's rows with ``vehicle``, ``lane`` and ``tyre`` of their task (by key)
    added."""
    tasks = {t.key: t for t in study.iter_tasks()}
    return [{**r, "vehicle": tasks[r["key"]].vehicle, "lane": tasks[r["key"]].lane,
             "tyre": tasks[r["key"]].tyre}
            if r["key"] in tasks else dict(r) for r in rows]


def _dims(study: Study) -> list[str]:
    """Grid columns of the tables (vehicle, lane and tyre only with those dimensions)."""
    base = ["sample", "speed", "description", "backend"]
    if study.has_vehicle_grid:
        base += ["vehicle", "lane_offset"]
    return [*base, "tyre"] if study.tyres else base


def _cells(r: dict[str, Any], study: Study) -> list[Any]:
    cells = [r["sample"], r["speed"], r["description"], r["backend"]]
    if study.has_vehicle_grid:
        cells += [r.get("vehicle", ""), r.get("lane")]
    if study.tyres:
        cells.append(r.get("tyre", ""))
    return cells


def metrics_table(study: Study, rows: Sequence[dict[str, Any]]) -> tuple[list[str], list[list]]:
    """Wide tidy table: header and one row per stored task (given in grid order).

    Metrics missing from a row (failed task) are NaN.
    """
    names = list(study.metric_names)
    extra = sorted({n for r in rows for n in r["metrics"]} - set(names))
    names += extra
    header = [*_dims(study), "status", *names]
    body = [[*_cells(r, study), r["status"],
             *[r["metrics"].get(n, math.nan) for n in names]] for r in rows]
    return header, body


def _column(rows: Sequence[dict[str, Any]], name: str) -> dict[tuple, float]:
    return {(r["sample"], r["speed"], r["description"], r["backend"], r.get("vehicle", ""),
             r.get("lane"), r.get("tyre", "")):
            r["metrics"].get(name, math.nan) if r["status"] == "ok" else math.nan
            for r in rows}


def summarize(study: Study, rows: Sequence[dict[str, Any]]) -> tuple[list[str], list[list]]:
    """Summary statistics per speed x description x backend (x vehicle x lane) (x tyre)
    x metric.

    Returns
    -------
    header : list of str
        ``speed, description, backend, [vehicle, lane_offset,] [tyre,] metric, n, mean,
        std, p<q>..., reference, n_pairs, diff_mean, diff_std, diff_low, diff_high,
        reference_backend, n_pairs_backend, bdiff_mean, bdiff_std, bdiff_low,
        bdiff_high``, with the vehicle / lane dimensions ``reference_vehicle,
        n_pairs_vehicle, vdiff_*, reference_lane, n_pairs_lane, ldiff_*``, with the tyre
        dimension ``reference_tyre, n_pairs_tyre, tdiff_*``; then per difference prefix
        ``<prefix>_band, <prefix>_margin, <prefix>_tost_p, <prefix>_verdict`` (module
        docstring).
    body : list of rows
        In grid order (speed, description, backend[, vehicle, lane][, tyre]), metrics in
        output order.
    """
    names = metrics_table(study, rows)[0][len(_dims(study)) + 1:]
    pct = [f"p{p:g}" for p in study.percentiles]
    grid = study.has_vehicle_grid
    stats = ["n_pairs", "diff_mean", "diff_std", "diff_low", "diff_high"]

    def block(ref: str, suffix: str, letter: str) -> list[str]:
        return [ref, *[f"{c}_{suffix}" if c == "n_pairs" else f"{letter}{c}" for c in stats]]

    header = ["speed", "description", "backend", *(["vehicle", "lane_offset"] if grid else []),
              *(["tyre"] if study.tyres else []),
              "metric", "n", "mean", "std", *pct, "reference", *stats,
              *block("reference_backend", "backend", "b")]
    if grid:
        header += [*block("reference_vehicle", "vehicle", "v"),
                   *block("reference_lane", "lane", "l")]
    if study.tyres:
        header += block("reference_tyre", "tyre", "t")
    for prefix in _prefixes(study):
        header += [f"{prefix}_{c}" for c in ("band", "margin", "tost_p", "verdict")]
    body: list[list] = []
    cols = {n: _column(rows, n) for n in names}
    for v in study.speeds:
        for d in study.descriptions:
            for b in study.backends:
                for veh in study.vehicle_axis:
                    for lane in study.lane_axis:
                        for tyre in study.tyre_axis:
                            for n in names:
                                body.append(_summary_row(study, cols[n],
                                                         (v, d, b, veh, lane, tyre), n, len(pct)))
    return header, body


def _prefixes(study: Study) -> list[str]:
    """The paired-difference prefixes of the summary, in column order."""
    return ["diff", "bdiff", *(["vdiff", "ldiff"] if study.has_vehicle_grid else []),
            *(["tdiff"] if study.tyres else [])]


def _series(study: Study, col: dict[tuple, float], cell: tuple, **change: Any) -> np.ndarray:
    """The per-sample values of one grid cell ``(speed, description, backend, vehicle,
    lane, tyre)`` of a metric column, with some of its coordinates replaced (``change``:
    ``description``, ``backend``, ``vehicle``, ``lane``, ``tyre``)."""
    v, d, b, veh, lane, tyre = cell
    d, b = change.get("description", d), change.get("backend", b)
    veh, lane = change.get("vehicle", veh), change.get("lane", lane)
    tyre = change.get("tyre", tyre)
    return np.array([col.get((i, v, d, b, veh, lane, tyre), math.nan)
                     for i in range(study.samples)])


def _summary_row(study: Study, col: dict[tuple, float], cell: tuple, name: str,
                 n_pct: int) -> list[Any]:
    """One summary row: the statistics of ``cell`` and its paired differences."""
    v, d, b, veh, lane, tyre = cell
    x = _series(study, col, cell)
    ok = x[np.isfinite(x)]
    if ok.size:
        mean = float(np.mean(ok))
        std = float(np.std(ok, ddof=1)) if ok.size > 1 else math.nan
        qs = [float(q) for q in np.percentile(ok, study.percentiles)]
    else:
        mean, std, qs = math.nan, math.nan, [math.nan] * n_pct
    verdicts: list[Any] = []
    quantity = name.partition("@")[0]

    def diff(ref: np.ndarray) -> list[Any]:
        p = paired_difference(x, ref, study.confidence)
        ref_ok = ref[np.isfinite(ref)]
        band = study.error_band.get(quantity, default_error_band(
            name, float(np.mean(ref_ok)) if ref_ok.size else math.nan))
        margin = study.margins.get(quantity, band)
        verdicts.extend([band, margin, tost_p(p, margin),
                         verdict(p, band, margin, study.confidence)])
        return [p.n, p.mean, p.std, p.low, p.high]

    rb = study.reference_backend
    row = [v, d, b, *([veh, lane] if study.has_vehicle_grid else []),
           *([tyre] if study.tyres else []), name, int(ok.size),
           mean, std, *qs, study.reference,
           *diff(_series(study, col, cell, description=study.reference)),
           rb, *diff(_series(study, col, cell, backend=rb))]
    if study.has_vehicle_grid:
        rl = study.reference_lane if study.lane_offsets else 0.0
        row += [study.reference_vehicle,
                *diff(_series(study, col, cell, vehicle=study.reference_vehicle)),
                rl, *diff(_series(study, col, cell, lane=rl))]
    if study.tyres:
        row += [study.reference_tyre,
                *diff(_series(study, col, cell, tyre=study.reference_tyre))]
    return row + verdicts


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (np.floating,)):
        return repr(float(v))
    return str(v)


def csv_text(header: Sequence[str], body: Sequence[Sequence[Any]]) -> str:
    """A table as CSV text, floats as ``repr`` (bit-exact round trip), ``\\n`` line ends."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for row in body:
        w.writerow([_fmt(v) for v in row])
    return buf.getvalue()


def write_csv(path: str | os.PathLike[str], header: Sequence[str],
              body: Sequence[Sequence[Any]]) -> None:
    """Write a table as CSV (see :func:`csv_text`), atomically."""
    from roadsurf.paths import atomic_path

    with atomic_path(path) as tmp:
        tmp.write_bytes(csv_text(header, body).encode("utf-8"))


def read_csv(path: str | os.PathLike[str]) -> tuple[list[str], list[list[str]]]:
    """Read a CSV written by :func:`write_csv` (all cells as text)."""
    with open(path, newline="", encoding="utf-8") as fh:
        r = list(csv.reader(fh))
    return r[0], r[1:]


def read_metrics(path: str | os.PathLike[str], as_: str = "dict") -> Any:
    """Read a study's ``metrics.csv`` (or its folder) as columns.

    ``as_="pandas"`` gives a ``pandas.DataFrame``, ``as_="xarray"`` an ``xarray.Dataset``
    over the grid dimensions (:func:`vbi_backends.labelled.metrics_table`; extra ``io``).

    Returns
    -------
    dict of str to ndarray, each of shape (n_tasks,)
        ``sample`` (int), ``speed`` (float, m/s), ``description``, ``backend``,
        ``status`` (str) and one float column per metric, exactly as stored
        (the CSV holds ``repr`` floats).

    Examples
    --------
    >>> m = read_metrics("demo-results")                          # doctest: +SKIP
    >>> sel = (m["description"] == "identical") & (m["speed"] == 20.0)  # doctest: +SKIP
    >>> m["daf_deflection"][sel].mean()                            # doctest: +SKIP
    """
    p = os.fspath(path)
    if os.path.isdir(p):
        p = os.path.join(p, "metrics.csv")
    header, rows = read_csv(p)
    cols = list(zip(*rows)) if rows else [()] * len(header)
    out: dict[str, np.ndarray] = {}
    for name, col in zip(header, cols):
        if name == "sample":
            out[name] = np.array(col, dtype=int)
        elif name in ("description", "backend", "status", "vehicle", "tyre"):
            out[name] = np.array(col, dtype=str)
        else:
            out[name] = np.array([float(v) for v in col], dtype=float)
    if as_ != "dict":
        from ..labelled import metrics_table

        return metrics_table(out, as_)
    return out
