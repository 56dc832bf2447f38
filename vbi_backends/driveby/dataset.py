"""The labelled drive-by dataset and its score card (``vbi driveby`` outputs).

:func:`long_table` turns the study's wide ``metrics.csv`` (one row per task, columns
``<feature>@<class>@<damage>``) into one row per CROSSING with the labels ``road_class``
and ``damage`` and the damage indices ``di_sensor_<w> = f_healthy - f_sensor_<w>`` (Hz).
:func:`write_dataset` writes it as ``dataset.csv``, ``dataset.npz`` (the same columns;
members stored with a fixed time stamp, so equal data give equal bytes) and
``data_dictionary.md``. :func:`write_scorecard` writes ``report.md`` with figures:
frequency error against speed and roughness, ROC curves, left against right sensors,
and the AUC tables with bootstrap intervals and the paired effect of the road
description.
"""

from __future__ import annotations

import io
import math
import zipfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .identify import auc_interval, paired_auc_difference, roc_auc, roc_curve

__all__ = ["DICTIONARY", "long_table", "write_dataset", "write_scorecard"]

#: Column meanings (prefixes of the per-wheel / per-axle features).
DICTIONARY = {
    "sample": "Monte Carlo sample (the random road and the sensor noise), 0-based",
    "speed": "vehicle speed, m/s",
    "description": "road surface description (identical / independent / isotropic / surface)",
    "backend": "interaction backend",
    "vehicle": "grid vehicle entry (when the grid has vehicles)",
    "lane": "lane offset of the grid, m (when the grid has lanes)",
    "road_class": "ISO 8608 class of the road (the same realisation scaled)",
    "damage": "damage state label ([[driveby.damage]])",
    "f_true": "first natural frequency of the (damaged) bridge, Hz",
    "f_exact_": "bridge peak of the exact contact-point response of wheel <w>, Hz",
    "f_sensor_": "bridge peak of the contact point rebuilt from the recorded accelerations, Hz",
    "rms_sensor_": "band rms of the rebuilt contact point on the deck, m",
    "f_residual_": "bridge peak of the two-axle residual of track L/R/C, Hz",
    "f_lr_": "bridge peak of the left-right contact-point difference of axle i, Hz",
    "rms_lr_": "band rms of the left-right difference of axle i, m",
    "di_sensor_": "damage index f_healthy - f_sensor_<w>, Hz (larger = more damage)",
    "di_residual_": "damage index f_healthy - f_residual of the track, Hz",
}


def long_table(metrics: Mapping[str, np.ndarray], classes: Sequence[str],
               labels: Sequence[str], f_healthy: float) -> dict[str, np.ndarray]:
    """One row per crossing from the wide task table (module docstring).

    Parameters
    ----------
    metrics : mapping of str to ndarray
        :func:`vbi_backends.study.read_metrics` of the benchmark's folder.
    classes, labels : sequence of str
        Roughness classes and damage labels of the benchmark.
    f_healthy : float
        First frequency of the healthy bridge, Hz.
    """
    metrics = dict(metrics)
    if "lane_offset" in metrics:          # the study's column name of the lane grid
        metrics["lane"] = metrics.pop("lane_offset")
    dims = [k for k in ("sample", "speed", "description", "backend", "vehicle", "lane")
            if k in metrics]
    feats = sorted({k.split("@")[0] for k in metrics if k.count("@") == 2})
    cols: dict[str, list[Any]] = {k: [] for k in [*dims, "road_class", "damage", *feats]}
    n = len(metrics["sample"])
    for i in range(n):
        for c in classes:
            for lab in labels:
                for k in dims:
                    cols[k].append(metrics[k][i])
                cols["road_class"].append(c)
                cols["damage"].append(lab)
                for f in feats:
                    v = metrics.get(f"{f}@{c}@{lab}")
                    cols[f].append(float(v[i]) if v is not None else math.nan)
    out = {k: np.asarray(v) for k, v in cols.items()}
    for f in feats:
        for src in ("f_sensor_", "f_residual_"):
            if f.startswith(src):
                out["di_" + f[2:]] = f_healthy - out[f]
    return out


def _describe(col: str) -> str:
    if col in DICTIONARY:
        return DICTIONARY[col]
    for k, v in DICTIONARY.items():
        if k.endswith("_") and col.startswith(k):
            return v.replace("<w>", col[len(k):]).replace("axle i", f"axle {col[len(k):]}")
    return ""


def _npz_bytes(table: Mapping[str, np.ndarray]) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for k, v in table.items():
            arr = io.BytesIO()
            np.lib.format.write_array(arr, np.asarray(v), allow_pickle=False)
            info = zipfile.ZipInfo(f"{k}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            z.writestr(info, arr.getvalue())
    return buf.getvalue()


def write_dataset(folder: str | Path, table: Mapping[str, np.ndarray]) -> dict[str, Path]:
    """Write ``dataset.csv``, ``dataset.npz`` and ``data_dictionary.md`` into ``folder``."""
    from roadsurf.paths import atomic_path

    folder = Path(folder)
    sig = sorted(k for k in table if k.startswith("sig_"))
    keys = [k for k in table if not k.startswith("sig_")]
    n = len(table[keys[0]])
    arrays = {k: table[k] for k in keys}
    if sig:
        wheels = sorted({k.rsplit("_", 1)[0][len("sig_"):] for k in sig})
        npts = len(sig) // len(wheels)
        arrays["signals"] = np.stack([np.stack([table[f"sig_{w}_{j:03d}"] for j in range(npts)],
                                               axis=1) for w in wheels], axis=1)
        arrays["signal_wheels"] = np.asarray(wheels)
        arrays["signal_position"] = np.linspace(0.0, 1.0, npts)
    lines = [",".join(keys)]
    for i in range(n):
        cells = []
        for k in keys:
            v = table[k][i]
            cells.append(repr(float(v)) if isinstance(v, (float, np.floating)) else str(v))
        lines.append(",".join(cells))
    out = {"csv": folder / "dataset.csv", "npz": folder / "dataset.npz",
           "dictionary": folder / "data_dictionary.md"}
    with atomic_path(out["csv"]) as p:
        p.write_text("\n".join(lines) + "\n")
    with atomic_path(out["npz"]) as p:
        p.write_bytes(_npz_bytes(arrays))
    doc = ["# Drive-by dataset: data dictionary", "",
           f"{n} crossings, one row each, in `dataset.csv` and `dataset.npz` (the same "
           "columns; `numpy.load`). Frequencies in Hz, lengths in m; NaN: no peak in the "
           "search band (or a failed task).", "", "| column | meaning |", "|---|---|"]
    doc += [f"| `{k}` | {_describe(k)} |" for k in keys]
    if sig:
        doc += ["| `signals` (NPZ only) | rebuilt contact point of each wheel, band-passed "
                "0.5-20 Hz, at equally spaced positions of the wheel on the deck, m; shape "
                "(n_crossings, n_wheels, n_points) |",
                "| `signal_wheels`, `signal_position` (NPZ only) | the wheels of `signals` and "
                "the positions as a fraction of the wheel's path on the deck |"]
    with atomic_path(out["dictionary"]) as p:
        p.write_text("\n".join(doc) + "\n")
    return out


def _sel(table: Mapping[str, np.ndarray], **eq: Any) -> np.ndarray:
    m = np.ones(len(table["sample"]), dtype=bool)
    for k, v in eq.items():
        m &= table[k] == v
    return m


def _indices(table, channel, cls, desc, lab) -> np.ndarray:
    """Damage indices ``di_<channel>`` of one (class, description, damage) cell, ordered
    by (speed, sample); ``channel`` is ``sensor_<w>`` or ``residual_<side>``."""
    m = _sel(table, road_class=cls, description=desc, damage=lab)
    order = np.lexsort((table["sample"][m], table["speed"][m]))
    return table[f"di_{channel}"][m][order]


def write_scorecard(folder: str | Path, table: Mapping[str, np.ndarray], *,
                    classes: Sequence[str], labels: Sequence[str], f_healthy: float,
                    seed: int = 0, figures: bool = True, reference: str | None = None
                    ) -> Path:
    """Write ``report.md`` (and ``figures/driveby_*.png``) of a drive-by benchmark."""
    from roadsurf.paths import atomic_path

    folder = Path(folder)
    chans = sorted(k[len("di_"):] for k in table if k.startswith("di_sensor_"))
    ch = chans[0]
    scored = [ch, *sorted(k[len("di_"):] for k in table if k.startswith("di_residual_"))[:1]]
    descs = list(dict.fromkeys(table["description"].tolist()))
    ref = reference if reference in descs else ("isotropic" if "isotropic" in descs
                                                else descs[0])
    speeds = sorted(set(table["speed"].tolist()))
    lines = ["# Drive-by benchmark score card", "",
             f"{len(table['sample'])} crossings; healthy first frequency {f_healthy:.4f} Hz; "
             f"damage index DI = f_healthy - f_identified (Hz) of channel `{ch}` (the "
             f"contact point rebuilt from the sensors) unless stated; "
             "AUC of DI, damaged against healthy crossings (0.5 = no detection, 1 = perfect), "
             "95 % percentile bootstrap intervals (2000 draws, seeded).", ""]
    # frequency error
    lines += ["## Identified frequency error (healthy bridge)", "",
              "| class | " + " | ".join(f"{v:g} m/s" for v in speeds) + " |",
              "|---|" + "---|" * len(speeds)]
    err = {}
    for c in classes:
        row = []
        for v in speeds:
            m = _sel(table, road_class=c, damage=labels[0], speed=v)
            e = np.abs(table[f"f_{ch}"][m] - table["f_true"][m])
            err[c, v] = float(np.nanmean(e)) if np.any(np.isfinite(e)) else math.nan
            row.append(f"{err[c, v]:.3f}")
        lines.append(f"| {c} | " + " | ".join(row) + " |")
    lines += ["", "mean |f_sensor - f_true| over samples and descriptions, Hz.", ""]
    # AUC table
    lines += ["## Detectability (ROC AUC)", "",
              "| class | description | damage | channel | AUC | 95 % CI |",
              "|---|---|---|---|---|---|"]
    for c in classes:
        for d in descs:
            for k in scored:
                h = _indices(table, k, c, d, labels[0])
                for lab in labels[1:]:
                    x = _indices(table, k, c, d, lab)
                    lo, hi = auc_interval(h, x, seed=seed)
                    lines.append(f"| {c} | {d} | {lab} | {k} | {roc_auc(h, x):.3f} | "
                                 f"[{lo:.3f}, {hi:.3f}] |")
    lines += ["", f"## Paired effect of the road description (AUC minus AUC of `{ref}`)", "",
              "| class | description | damage | difference | 95 % CI |", "|---|---|---|---|---|"]
    for c in classes:
        for d in descs:
            if d == ref:
                continue
            for lab in labels[1:]:
                args = [_indices(table, ch, c, dd, ll) for dd in (d, ref)
                        for ll in (labels[0], lab)]
                diff, lo, hi = paired_auc_difference(*args, seed=seed)
                lines.append(f"| {c} | {d} | {lab} | {diff:+.3f} | [{lo:+.3f}, {hi:+.3f}] |")
    lines += ["", "Samples resampled jointly (the same road realisation under both "
              "descriptions): a paired interval.", ""]
    # left vs right
    lr = [c for c in chans if c.endswith(("L", "R"))]        # sensor_<axle><side>
    if lr:
        lines += ["## Left against right sensors", "",
                  "| class | damage | " + " | ".join(f"AUC {c[len('sensor_'):]}" for c in lr)
                  + " |",
                  "|---|---|" + "---|" * len(lr)]
        for c in classes:
            for lab in labels[1:]:
                vals = [roc_auc(np.concatenate([_indices(table, k, c, d, labels[0])
                                                for d in descs]),
                                np.concatenate([_indices(table, k, c, d, lab) for d in descs]))
                        for k in lr]
                lines.append(f"| {c} | {lab} | " + " | ".join(f"{v:.3f}" for v in vals) + " |")
        lines.append("")
    if figures:
        lines += _figures(folder, table, classes, labels, descs, speeds, ch, lr, err)
    out = folder / "report.md"
    with atomic_path(out) as p:
        p.write_text("\n".join(lines) + "\n")
    return out


def _figures(folder: Path, table, classes, labels, descs, speeds, ch, lr, err) -> list[str]:
    """Draw the three score-card figures; returns their Markdown lines."""
    from matplotlib.figure import Figure

    fdir = folder / "figures"
    fdir.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=(10, 3.2))
    ax = fig.subplots(1, 3)
    for c in classes:
        ax[0].plot(speeds, [err[c, v] for v in speeds], "o-", label=f"class {c}")
    ax[0].set_xlabel("speed [m/s]")
    ax[0].set_ylabel("|f_id - f_1| [Hz]")
    ax[0].set_title("frequency error (healthy)")
    ax[0].legend(fontsize="small")
    d = descs[-1]
    for c in classes:
        for lab in labels[1:]:
            fpr, tpr = roc_curve(_indices(table, ch, c, d, labels[0]),
                                 _indices(table, ch, c, d, lab))
            ax[1].step(fpr, tpr, where="post", label=f"{c}, {lab}")
    ax[1].plot([0, 1], [0, 1], "k:", lw=0.8)
    ax[1].set_xlabel("false-positive rate")
    ax[1].set_ylabel("true-positive rate")
    ax[1].set_title(f"ROC ({d}, channel {ch})")
    ax[1].legend(fontsize="x-small")
    width = 0.8 / max(len(lr), 1)
    for j, k in enumerate(lr):
        vals = [roc_auc(np.concatenate([_indices(table, k, c, dd, labels[0]) for dd in descs]),
                        np.concatenate([_indices(table, k, c, dd, labels[-1]) for dd in descs]))
                for c in classes]
        ax[2].bar(np.arange(len(classes)) + j * width, vals, width, label=k[len("sensor_"):])
    ax[2].set_xticks(np.arange(len(classes)) + 0.4 - width / 2, [f"class {c}" for c in classes])
    ax[2].set_ylim(0, 1)
    ax[2].set_ylabel(f"AUC ({labels[-1]})")
    ax[2].set_title("left vs right sensors")
    ax[2].legend(fontsize="x-small")
    fig.tight_layout()
    fig.savefig(fdir / "driveby_scorecard.png", dpi=90)
    return ["## Figures", "", "![score card](figures/driveby_scorecard.png)", ""]
