"""Road tables -> roads: spectra, descriptions, road files and measured pairs.

* road spectra: ``class`` (ISO 8608), ``gd0`` (with ``w``, ``n0``, ``n_min``,
  ``n_max``), ``iri`` or a ``psd`` table (:func:`road_psd`; a spectrum file
  ``psd = "psd.json"``: :func:`inline_psd_file`);
* road descriptions (the ``coherence`` of :func:`roadsurf.tracks`): one of
  :data:`DESCRIPTIONS` or the path of a coherence fit file written by
  ``roadsurf fit-coherence -o fit.json`` (:func:`road_coherence`); with a
  measured left/right pair (``[road] measured``) also :data:`MEASURED_DESCRIPTIONS`
  (:func:`measured_road`, :func:`measured_lines`; the statistics of the pair
  are :func:`roadsurf.measured.analyse_measured`);
* road files (``vbi run`` ``[road] file``): roadsurf's own profile / tracks
  NPZ, CSV or JSON files, or an NPZ with arrays ``x``, ``z`` (and ``y``)
  (:func:`read_road_file`);
* the generated road: one track per wheel path (:func:`wheel_paths`).
"""

from __future__ import annotations

import functools
import os
import zipfile
from collections.abc import Callable, Mapping
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

import roadsurf as rs
from roadsurf.checks import check_finite_array
from roadsurf.files import read_json
from roadsurf.measured import MeasuredRoad, analyse_measured, detrend_lines

from .paths import file_digest, resolve_path

__all__ = [
    "DESCRIPTIONS",
    "MEASURED_DESCRIPTIONS",
    "MEASURED_PATH_TOLERANCE",
    "ROAD_SPECTRUM_KEYS",
    "inline_psd_file",
    "is_fit_file",
    "measured_lines",
    "measured_road",
    "read_measured",
    "read_psd_file",
    "read_road_file",
    "road_coherence",
    "road_psd",
    "wheel_paths",
]

#: Built-in road surface descriptions (``coherence=`` of :func:`roadsurf.tracks`).
#: A description may also be the path of a coherence fit file (``*.json``).
DESCRIPTIONS: tuple[str, ...] = ("identical", "independent", "isotropic", "surface")

#: Road descriptions built from a measured left/right pair (``[road] measured``):
#: ``"measured"`` is the file itself, ``"measured-fit"`` its statistical twin
#: (:func:`measured_road`).
MEASURED_DESCRIPTIONS: tuple[str, ...] = ("measured", "measured-fit")

#: Largest distance (m) between a measured line and the wheel path it is used for
#: when the file's offsets are matched to the wheel paths (:func:`measured_lines`).
MEASURED_PATH_TOLERANCE = 0.05

#: Keys of a road spectrum table (``[road]`` of a study or a generated scenario road).
ROAD_SPECTRUM_KEYS: tuple[str, ...] = (
    "class", "gd0", "iri", "w", "n0", "n_min", "n_max", "psd")


def road_psd(table: Mapping[str, Any]) -> Any:
    """The :class:`roadsurf.RoadPSD` of a road table (keys :data:`ROAD_SPECTRUM_KEYS`).

    Exactly one of ``class`` (ISO 8608 ``"A"``..``"H"``), ``gd0`` (m^3, with
    optional ``w``, ``n0``, ``n_min``, ``n_max``), ``iri`` (m/km: the ISO 8608
    spectrum with those ``w``/band whose ensemble-mean IRI is that value,
    :meth:`roadsurf.ISO8608.from_iri`) or ``psd`` (a spectrum file's table,
    :func:`inline_psd_file`, or a table in the format of
    :meth:`roadsurf.RoadPSD.to_dict`).

    Raises
    ------
    ValueError
        None or several of them, or a spectrum roadsurf refuses.
    """
    given = [k for k in ("class", "gd0", "iri", "psd") if k in table]
    if len(given) != 1:
        raise ValueError("give exactly one of 'class' (ISO 8608 'A'..'H'), 'gd0' (m^3), "
                         "'iri' (expected IRI, m/km, of an ISO 8608 spectrum) or 'psd' (a "
                         f"spectrum table); got {given or 'none'}")
    kw = {k: table[k] for k in ("w", "n0", "n_min", "n_max") if k in table}
    if "psd" in table:
        if not isinstance(table["psd"], Mapping):
            raise ValueError(f"psd must be a table with a 'type' or a spectrum file "
                             f"\"psd.json\" (read_psd_file); got {table['psd']!r}")
        if kw:
            raise ValueError(f"{next(iter(kw))!r} cannot be combined with 'psd' (put it "
                             "inside the psd table)")
        return rs.psd_from_dict(dict(table["psd"]))
    if "class" in table:
        return rs.ISO8608(str(table["class"]), **kw)
    if "iri" in table:
        return rs.ISO8608.from_iri(table["iri"], **kw)
    return rs.ISO8608(gd0=table["gd0"], **kw)


def read_psd_file(path: Any, base_dir: str | os.PathLike[str] | None = None,
                  where: str = "[road] psd") -> dict[str, Any]:
    """The spectrum table in a JSON file: :meth:`roadsurf.RoadPSD.to_dict` of any
    spectrum, as ``vbi measured --psd`` writes it (read by :func:`roadsurf.psd_from_dict`).

    Raises
    ------
    ValueError
        A missing file, not JSON, or not a spectrum (naming ``where`` and the file).
    """
    p = resolve_path(path, base_dir, where)
    if not p.is_file():
        raise ValueError(f"{where}: spectrum file {str(p)!r} not found")
    try:
        table = read_json(p)
        rs.psd_from_dict(dict(table))
    except ValueError as exc:
        raise ValueError(f"{where}: {str(p)!r} is not a spectrum file ({exc})") from None
    return table


def inline_psd_file(table: Mapping[str, Any], base_dir: str | os.PathLike[str] | None = None,
                    where: str = "[road] psd") -> dict[str, Any]:
    """A copy of a road table in which ``psd = "file.json"`` is replaced by the file's
    spectrum table (:func:`read_psd_file`), so the table holds the spectrum itself."""
    out = dict(table)
    if isinstance(out.get("psd"), str):
        out["psd"] = read_psd_file(out["psd"], base_dir, where)
    return out


def is_fit_file(description: Any) -> bool:
    """Whether a road description names a coherence fit file (a ``.json`` path)."""
    return isinstance(description, str) and description.lower().endswith(".json")


def road_coherence(description: Any, base_dir: str | os.PathLike[str] | None = None,
                   where: str = "coherence") -> Any:
    """The ``coherence=`` argument of :func:`roadsurf.tracks` for a road description.

    Parameters
    ----------
    description : str
        One of :data:`DESCRIPTIONS`, or the path of a coherence fit file
        (``roadsurf fit-coherence -o fit.json``, :meth:`roadsurf.CoherenceFit.to_json`),
        resolved against ``base_dir``.

    Returns
    -------
    str or roadsurf.CoherenceFit

    Raises
    ------
    ValueError
        Unknown description, or a fit file that is missing or not a fit.
    """
    if isinstance(description, str) and description in DESCRIPTIONS:
        return description
    if not is_fit_file(description):
        raise ValueError(f"{where} must be one of {', '.join(map(repr, DESCRIPTIONS))} or a "
                         f"coherence fit file (*.json); got {description!r}")
    p = resolve_path(description, base_dir, where)
    if not p.is_file():
        raise ValueError(f"{where}: coherence fit file {str(p)!r} not found")
    try:
        return rs.CoherenceFit.read(p)  # the one fit-file loader: names the file and the key
    except ValueError as exc:
        why = str(exc).removeprefix(f"{p}: ")  # the key at fault and what is allowed
        raise ValueError(f"{where}: {str(p)!r} is not a coherence fit file ({why})") from None


def wheel_paths(vehicle: Any, lane_offset: float) -> np.ndarray:
    """Distinct lateral paths (m, ascending) where the wheels of ``vehicle`` read the road.

    A wheel reads the road at ``lane_offset + wheel_road_y`` (the positions it
    averages: both sides of a lumped planar axle), or at its contact point.
    """
    ys: list[float] = []
    for j, road_y in enumerate(vehicle.wheel_road_y):
        pts = road_y if len(road_y) else (vehicle.wheel_y[j],)
        ys.extend(lane_offset + float(y) for y in pts)
    return np.unique(np.round(np.asarray(ys), 12))


def read_road_file(path: str | os.PathLike[str], where: str = "[road] file") -> Any:
    """Read a road file for a scenario: what roadsurf writes, or a plain ``x, z[, y]`` NPZ.

    Accepted: a roadsurf tracks file (``x_m, z0_m, z1_m, ...`` as NPZ, CSV or
    JSON; :meth:`roadsurf.Tracks.load`), a roadsurf profile file (``x_m, z_m``;
    :meth:`roadsurf.Profile.load`), a roadsurf surface (``.npz``/``.crg``;
    :meth:`roadsurf.Surface.load`), or an NPZ with arrays ``x`` (nx,), ``z``
    ((nx,) or (n_tracks, nx)) and, for tracks, ``y`` (n_tracks,).

    Raises
    ------
    ValueError
        Missing file, unknown suffix, or a file none of the readers accepts
        (the message names the file and each reader's reason).
    """
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"{where}: road file {str(p)!r} not found")
    suffix = p.suffix.lower()
    if suffix not in (".npz", ".csv", ".json", ".crg", ".erd"):
        raise ValueError(f"{where}: road file {str(p)!r} must be .npz, .csv, .json, .crg "
                         "or .erd")
    if suffix == ".erd":  # UMTRI ERD: one channel -> profile, several -> tracks (offsets)
        try:
            return rs.read_road(p)
        except ValueError as exc:
            raise ValueError(f"{where}: cannot read road file {str(p)!r} ({exc})") from None
    if suffix == ".npz":
        plain = _read_plain_npz(p, where)
        if plain is not None:
            return plain
    readers: list[tuple[str, Callable[[Any], Any]]] = [
        ("tracks", rs.Tracks.load), ("profile", rs.Profile.load)]
    if suffix in (".npz", ".crg"):
        readers.append(("surface", rs.Surface.load))
    reasons = []
    for kind, reader in readers:
        try:
            return reader(p)
        except (ValueError, KeyError, OSError, EOFError, zipfile.BadZipFile) as exc:
            reasons.append(f"as {kind}: {exc}")
    raise ValueError(f"{where}: cannot read road file {str(p)!r} (" + "; ".join(reasons) + ")")


def _read_plain_npz(p: Path, where: str) -> Any:
    """An NPZ with arrays ``x``, ``z`` (and ``y``), or ``None`` if it has no ``x``/``z``."""
    try:
        with np.load(p, allow_pickle=False) as z:
            if "x" not in z.files or "z" not in z.files:
                return None
            road = SimpleNamespace(x=np.asarray(z["x"], dtype=float),
                                   z=np.asarray(z["z"], dtype=float))
            if "y" in z.files:
                road.y = np.asarray(z["y"], dtype=float)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise ValueError(f"{where}: {str(p)!r} is not a readable NPZ file "
                         f"({exc or type(exc).__name__})") from None
    return road


def read_measured(path: str | os.PathLike[str], offsets: Any = None,
                  where: str = "[road] measured") -> Any:
    """Read a measured left/right pair (ERD, CSV, NPZ or JSON tracks file) as Tracks.

    Parameters
    ----------
    path : path-like
        Any tracks file :func:`roadsurf.read_road` reads.
    offsets : sequence of 2 floats, optional
        Lateral offsets ``[y_right, y_left]`` of the two lines, m (y positive to
        the left, so ``y_right < y_left``); required
        when the file has no ``offsets_m`` metadata (a foreign ERD file),
        overriding it otherwise.

    Raises
    ------
    ValueError
        Missing or unreadable file, or not exactly two lines (naming ``where``).
    """
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"{where}: measured road file {str(p)!r} not found")
    if offsets is not None:
        off = check_finite_array(f"{where} offsets", offsets, ndim=1)
        if off.shape != (2,) or not off[0] < off[1]:
            raise ValueError(f"{where} offsets must be [y_right, y_left] in m, right line "
                             f"first (y positive to the left, so y_right < y_left); got "
                             f"{list(offsets)!r}")
        offsets = off.tolist()
    try:
        road = rs.read_road(p, offsets=offsets)
    except ValueError as exc:
        hint = (" (give the two lines' offsets [y_right, y_left] in m: [road] "
                "measured_offsets or vbi measured --offsets)"
                if "offsets" in str(exc) else "")
        raise ValueError(f"{where}: cannot read {str(p)!r}: {exc}{hint}") from None
    if not isinstance(road, rs.Tracks) or road.n_tracks != 2:
        got = f"{road.n_tracks} lines" if isinstance(road, rs.Tracks) else type(road).__name__
        raise ValueError(f"{where}: {str(p)!r} must hold a left/right pair (2 lines); "
                         f"got {got}")
    return road


@functools.lru_cache(maxsize=4)
def _measured_cached(path: str, digest: str, offsets: tuple[float, ...] | None,
                     where: str) -> MeasuredRoad:
    try:
        return analyse_measured(read_measured(path, offsets, where))
    except ValueError as exc:
        msg = str(exc)
        raise ValueError(msg if msg.startswith(where) else f"{where}: {msg}") from None


def measured_road(path: str | os.PathLike[str], offsets: Any = None,
                  where: str = "[road] measured") -> MeasuredRoad:
    """:func:`roadsurf.measured.analyse_measured` of the pair in ``path`` (:func:`read_measured`),
    cached per process by the file's path, bytes and ``offsets``."""
    off = None if offsets is None else tuple(float(v) for v in offsets)
    return _measured_cached(str(path), file_digest(path, where), off, where)


def measured_lines(road: Any, paths: Any, length: float,
                   where: str = "[road] measured") -> Any:
    """The measured lines used as the road under wheel paths ``paths``.

    Rule: if every wheel path has a measured line within
    :data:`MEASURED_PATH_TOLERANCE` of it, that line is used for it; otherwise,
    with exactly two wheel paths, the two lines are those paths in the same
    lateral order (the line of smaller ``y``, the right one, under the right
    wheel path; the file's offsets are then ignored). The road starts at the
    file's first sample (``x = 0``) and keeps the file's sampling; it is cut
    to the first sample at or beyond ``length``. Each line is then detrended
    (its least-squares line over that stretch removed,
    :func:`roadsurf.measured.detrend_lines`): the grade, datum and
    cross-fall of a measured file are not roughness on a bridge deck (the PSD
    estimate detrends its segments likewise).

    Parameters
    ----------
    road : roadsurf.Tracks
        The measured lines.
    paths : array_like, shape (n_paths,)
        Wheel paths, m, ascending.
    length : float
        Road length needed, m.

    Returns
    -------
    roadsurf.Tracks
        ``y = paths``.

    Raises
    ------
    ValueError
        Paths that match no rule, or a file shorter than ``length``.
    """
    ys = np.asarray(paths, dtype=float)
    d = np.abs(ys[:, None] - road.y[None, :])
    if np.all(d.min(axis=1) <= MEASURED_PATH_TOLERANCE):
        idx = d.argmin(axis=1)
    elif ys.size == 2 == road.n_tracks:
        idx = np.argsort(road.y)
    else:
        raise ValueError(f"{where}: the study's {ys.size} wheel paths {ys.tolist()} m match "
                         f"neither the measured lines at {road.y.tolist()} m (within "
                         f"{MEASURED_PATH_TOLERANCE:g} m) nor the two-path rule")
    x = road.x - road.x[0]
    if x[-1] < length:
        raise ValueError(f"{where}: the measured road is {x[-1]:.6g} m long; the study "
                         f"needs {length:.6g} m (approach + deck + vehicle + margin)")
    k = int(np.searchsorted(x, length)) + 1
    return rs.Tracks(x=x[:k], y=ys, z=detrend_lines(x[:k], road.z[idx, :k]),
                     meta={"measured": True, "detrended": "linear"})
