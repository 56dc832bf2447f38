"""ERD files (UMTRI's Engineering Research Division format, read by ProVAL and RoadRuf).

An ERD file holds several equally spaced channels (e.g. the left and right
elevation profiles): a text header (``ERDFILEV2``, the count line ``NCHAN,
NPTS, ..., DT, ..., storage``, keyword lines up to ``END``), then the numbers,
as text in the same file or as binary ``REAL*4``/``REAL*8`` in a ``.bin`` file
beside it (``road.erd`` + ``road.bin``; ``road.erd.bin`` is also read). Units
in ``UNITSNAM``/``XUNITS`` are converted to m, ``SCALFACT`` multiplies each
channel; the roadsurf metadata (spectrum, seed, offsets, column names) is
stored as JSON in ``HISTORY roadsurf-meta`` lines. Bad files are refused with
a ``ValueError`` naming the file, the line and the keyword. Round trips are
exact (``REAL*8`` binary, or text written with ``repr``).

This module depends on numpy and :mod:`roadsurf.paths` only, so the format
layer :mod:`roadsurf.files` dispatches ``.erd`` to it. See docs/iri.md (the
header as read and written, the fields, what is refused).
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .paths import atomic_paths

__all__ = [
    "ERD_UNITS",
    "LEFT_RIGHT_OFFSETS",
    "ErdData",
    "read_erd",
    "read_erd_columns",
    "write_erd",
    "write_erd_columns",
]

#: Length units understood in ``UNITSNAM`` / ``XUNITS``, -> metres.
ERD_UNITS = {
    "m": 1.0, "meter": 1.0, "meters": 1.0, "metre": 1.0, "metres": 1.0,
    "mm": 1e-3, "millimeter": 1e-3, "millimeters": 1e-3, "millimetre": 1e-3,
    "millimetres": 1e-3, "cm": 1e-2, "km": 1e3,
    "ft": 0.3048, "feet": 0.3048, "foot": 0.3048,
    "in": 0.0254, "inch": 0.0254, "inches": 0.0254, "mi": 1609.344, "mile": 1609.344,
    "miles": 1609.344,
}
#: Offsets (m, positive to the left) given to two channels named left/right when the
#: file has no roadsurf offsets: +-0.915 m, half the 1.83 m track of the seed paper.
LEFT_RIGHT_OFFSETS = (0.915, -0.915)
_BINARY = {"REAL*4": "<f4", "REAL*8": "<f8"}
_META_TAG = "roadsurf-meta"
_CHUNK = 60
_LIST_WIDTH = {"SHORTNAM": 8, "UNITSNAM": 8, "SCALFACT": 8, "LONGNAME": 32}


@dataclass(frozen=True, eq=False)
class ErdData:
    """Contents of an ERD file, converted to metres.

    Attributes
    ----------
    z : ndarray, shape (n_channels, npts)
        Channels, m (after ``UNITSNAM`` conversion and ``SCALFACT``).
    dx : float
        Sample interval, m.
    x0 : float
        Abscissa of the first sample, m (0 unless written by roadsurf).
    names : list of str
        Short channel names (``SHORTNAM``; ``ch1``, ``ch2``, ... if absent).
    long_names : list of str
        ``LONGNAME`` entries (may be empty strings).
    units : list of str
        Channel units as written in the file.
    x_units : str
        ``XUNITS`` as written in the file.
    title : str
    storage : str
        ``"TEXT"``, ``"REAL*4"`` or ``"REAL*8"``.
    keywords : dict[str, str]
        Other header lines (keyword -> value; repeated ones joined by newlines).
    meta : dict
        roadsurf metadata found in ``HISTORY roadsurf-meta`` lines.
    path : Path or None
    """

    z: np.ndarray
    dx: float
    x0: float = 0.0
    names: list[str] = field(default_factory=list)
    long_names: list[str] = field(default_factory=list)
    units: list[str] = field(default_factory=list)
    x_units: str = "m"
    title: str = ""
    storage: str = "TEXT"
    keywords: dict[str, str] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)
    path: Path | None = None

    @property
    def x(self) -> np.ndarray:
        """Abscissa ``x0 + i dx``, m, shape (npts,)."""
        return self.x0 + np.arange(self.z.shape[1]) * self.dx


# ----------------------------------------------------------------------------
# Reading
# ----------------------------------------------------------------------------

def _unit(p: Path, lineno: int, keyword: str, text: str) -> float:
    key = text.strip().lower().rstrip(".")
    if key not in ERD_UNITS:
        raise ValueError(f"{p}: line {lineno}: {keyword}: unknown length unit {text.strip()!r} "
                         f"(allowed: m, mm, cm, km, ft, in, mi)")
    return ERD_UNITS[key]


def _split_list(p: Path, lineno: int, keyword: str, value: str, nchan: int) -> list[str]:
    """Per-channel entries of a keyword line: fixed-width fields, else whitespace-separated."""
    width = _LIST_WIDTH[keyword]
    body = value.rstrip()
    fixed = [body[i * width:(i + 1) * width].strip() for i in range(nchan)]
    if all(fixed) and not body[nchan * width:].strip():
        return fixed
    tokens = body.split()
    if len(tokens) == nchan:
        return tokens
    if keyword == "LONGNAME":
        return [body.strip()] if nchan == 1 else fixed
    raise ValueError(f"{p}: line {lineno}: {keyword} must have one entry per channel "
                     f"(NCHAN = {nchan}, {width}-character fields or separated by spaces); "
                     f"got {value.strip()!r}")


def _count_line(p: Path, line: str) -> tuple[int, int, float, str]:
    fields = [f.strip() for f in line.split(",")]
    names = ("NCHAN", "NPTS")
    vals = []
    for i, name in enumerate(names):
        try:
            v = int(fields[i])
        except (IndexError, ValueError):
            v = 0
        if v < 1:
            got = fields[i] if i < len(fields) else "nothing"
            raise ValueError(f"{p}: line 2: {name} (field {i + 1}) must be a positive integer; "
                             f"got {got!r}")
        vals.append(v)
    try:
        dt = float(fields[5])
    except (IndexError, ValueError):
        dt = float("nan")
    if not (np.isfinite(dt) and dt > 0):
        got = fields[5] if len(fields) > 5 else "nothing"
        raise ValueError(f"{p}: line 2: DT (field 6, the sample interval) must be a positive "
                         f"number; got {got!r}")
    fmt = fields[7].upper() if len(fields) > 7 else ""
    if fmt in ("", "TEXT") or fmt.startswith("("):
        storage = "TEXT"
    elif fmt in _BINARY:
        storage = fmt
    else:
        raise ValueError(f"{p}: line 2: FORMAT (field 8) must be empty, TEXT, a Fortran format "
                         f"'(...)', REAL*4 or REAL*8; got {fields[7]!r}")
    return vals[0], vals[1], dt, storage


def _meta_from_history(history: list[str]) -> dict[str, Any]:
    parts = []
    for h in history:
        f = h.strip().split(" ", 2)
        if len(f) == 3 and f[0] == _META_TAG and f[1].isdigit():
            parts.append((int(f[1]), f[2]))
    if not parts:
        return {}
    try:
        d = json.loads("".join(c for _, c in sorted(parts)))
    except json.JSONDecodeError:
        return {}
    return d if isinstance(d, dict) else {}


def _text_data(p: Path, lines: list[str], first: int) -> np.ndarray:
    body = " ".join(lines).replace(",", " ")
    tokens = body.split()
    try:
        return np.array(tokens, dtype=float)
    except ValueError:
        for k, ln in enumerate(lines):  # slow path: the first bad number and its line
            for tok in ln.replace(",", " ").split():
                try:
                    float(tok)
                except ValueError:
                    raise ValueError(f"{p}: line {first + k}: {tok!r} is not a number") from None
        raise  # pragma: no cover


def _binary_path(p: Path) -> Path:
    for q in (p.with_suffix(".bin"), Path(str(p) + ".bin")):
        if q.is_file():
            return q
    raise ValueError(f"{p}: the header declares binary data but neither "
                     f"{p.with_suffix('.bin').name} nor {p.name}.bin exists beside it")


@dataclass
class _Header:
    """Keyword lines of an ERD header: ``kw`` (known: (line, value)), other keywords, HISTORY."""

    kw: dict[str, tuple[int, str]] = field(default_factory=dict)
    other: dict[str, str] = field(default_factory=dict)
    history: list[str] = field(default_factory=list)
    end: int = -1

    def text(self, key: str, default: str = "") -> str:
        return self.kw[key][1].strip() if key in self.kw else default


def _keyword_lines(p: Path, lines: list[str]) -> _Header:
    """Parse lines 3.. up to ``END`` (0-based index ``end``)."""
    h = _Header()
    for i in range(2, len(lines)):
        ln = lines[i]
        if not ln.strip():
            continue
        key, value = ln[:8].strip().upper(), ln[8:]
        if key == "END":
            h.end = i
            return h
        if not key or not re.fullmatch(r"[A-Z][A-Z0-9_]*", key):
            raise ValueError(f"{p}: line {i + 1}: header lines must start with an 8-character "
                             f"keyword (TITLE, SHORTNAM, UNITSNAM, XUNITS, ..., END); got "
                             f"{ln.strip()[:40]!r}")
        if key == "HISTORY":
            h.history.append(value)
        elif key in _LIST_WIDTH or key in ("TITLE", "XUNITS", "GENNAME"):
            h.kw[key] = (i + 1, value)
        else:
            h.other[key] = (h.other[key] + "\n" if key in h.other else "") + value.strip()
    raise ValueError(f"{p}: line {len(lines)}: END: the header has no END line")


def _channel_factors(p: Path, h: _Header, lists: dict[str, list[str]], nchan: int,
                     meta: dict[str, Any]) -> tuple[list[str], np.ndarray]:
    """Channel units as written and the factors to metres (``UNITSNAM`` x ``SCALFACT``)."""
    if "UNITSNAM" in lists:
        units = lists["UNITSNAM"]
        factors = np.array([_unit(p, h.kw["UNITSNAM"][0], "UNITSNAM", u) for u in units])
    else:
        units, factors = ["m"] * nchan, np.ones(nchan)
        meta["erd_assumed_units"] = "m"
    if "SCALFACT" in lists:
        try:
            factors = factors * np.array([float(s) for s in lists["SCALFACT"]])
        except ValueError:
            raise ValueError(f"{p}: line {h.kw['SCALFACT'][0]}: SCALFACT entries must be "
                             f"numbers; got {lists['SCALFACT']}") from None
    return units, factors


def _data(p: Path, lines: list[str], h: _Header, storage: str, nchan: int,
          npts: int) -> np.ndarray:
    """The numbers, shape (npts, nchan), checked against ``NCHAN x NPTS``."""
    count = nchan * npts
    if storage == "TEXT":
        data = _text_data(p, lines[h.end + 1:], h.end + 2)
    else:
        data = np.fromfile(_binary_path(p), dtype=_BINARY[storage]).astype(float)
    if data.size != count:
        where = "the data after END" if storage == "TEXT" else "the .bin file"
        raise ValueError(f"{p}: NPTS: the header (line 2) declares {npts} samples x {nchan} "
                         f"channels = {count} numbers but {where} holds {data.size}")
    return data.reshape(npts, nchan)


def read_erd(path: str | os.PathLike[str]) -> ErdData:
    """Read an ERD file (text, or header + ``.bin`` binary); see the module docstring.

    Parameters
    ----------
    path : path-like
        The ERD (header) file.

    Returns
    -------
    ErdData
        Channels converted to metres, ``dx`` in metres.

    Raises
    ------
    ValueError
        Malformed header (file, line and keyword named), unknown units, or
        fewer/more numbers than ``NCHAN x NPTS`` (``NPTS`` named).
    """
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"path {str(p)!r} does not exist or is not a file")
    with open(p, encoding="latin-1") as fh:
        lines = fh.read().splitlines()
    if not lines or not lines[0].strip().upper().startswith("ERDFILEV2"):
        got = lines[0].strip()[:20] if lines else "an empty file"
        raise ValueError(f"{p}: line 1: not an ERD file (expected 'ERDFILEV2.00'); got {got!r}")
    if len(lines) < 2:
        raise ValueError(f"{p}: line 2: missing the NCHAN, NPTS, ..., DT line")
    nchan, npts, dt, storage = _count_line(p, lines[1])
    h = _keyword_lines(p, lines)
    lists = {k: _split_list(p, h.kw[k][0], k, h.kw[k][1], nchan)
             for k in _LIST_WIDTH if k in h.kw}
    assumed: dict[str, Any] = {}
    units, factors = _channel_factors(p, h, lists, nchan, assumed)
    x_units = h.text("XUNITS", "m")
    if "XUNITS" in h.kw:
        x_factor = _unit(p, h.kw["XUNITS"][0], "XUNITS", x_units)
    else:
        x_factor, assumed["erd_assumed_x_units"] = 1.0, "m"
    z = _data(p, lines, h, storage, nchan, npts).T * factors[:, None]
    meta = _meta_from_history(h.history)
    x0 = meta.pop("x0_m", 0.0)
    meta.update(assumed)
    keywords = dict(h.other)
    if "GENNAME" in h.kw:
        keywords["GENNAME"] = h.text("GENNAME")
    if h.history:
        keywords["HISTORY"] = "\n".join(v.strip() for v in h.history)
    return ErdData(
        z=np.ascontiguousarray(z), dx=dt * x_factor,
        x0=float(x0) if isinstance(x0, (int, float)) else 0.0,
        names=lists.get("SHORTNAM", [f"ch{i + 1}" for i in range(nchan)]),
        long_names=lists.get("LONGNAME", [""] * nchan), units=units, x_units=x_units,
        title=h.text("TITLE"), storage=storage, keywords=keywords, meta=meta, path=p)


def read_erd_columns(path: str | os.PathLike[str]) -> tuple[dict[str, np.ndarray],
                                                            dict[str, Any]]:
    """An ERD file as roadsurf columns (``x_m`` and one column per channel) + metadata.

    Column names: those recorded by :func:`write_erd_columns`; otherwise
    ``z_m`` for one channel, ``z0_m, z1_m, ...`` for several. The metadata
    gets ``erd_title``, ``erd_channels`` (short names) and ``erd_units``; two
    channels named left/right (any case) without recorded offsets are returned
    right first, left second (offsets strictly increasing, as every roadsurf track
    set) with ``offsets_m`` from :data:`LEFT_RIGHT_OFFSETS`; ``erd_channels``
    follows that order.
    """
    d = read_erd(path)
    meta = dict(d.meta)
    nchan = d.z.shape[0]
    names = meta.pop("columns", None)
    if not (isinstance(names, list) and len(names) == nchan
            and all(isinstance(c, str) for c in names)):
        names = ["z_m"] if nchan == 1 else [f"z{i}_m" for i in range(nchan)]
    meta.setdefault("erd_title", d.title)
    meta["erd_channels"] = d.names
    meta["erd_units"] = d.units
    low = [n.lower() for n in d.names]
    order = list(range(nchan))
    if nchan == 2 and "offsets_m" not in meta and sorted(low) == ["left", "right"]:
        # tracks run right to left (offsets strictly increasing, the roadsurf and
        # Scenario rule): a Left, Right file (the usual order) is read as Right, Left
        order = [low.index("right"), low.index("left")]
        meta["offsets_m"] = [LEFT_RIGHT_OFFSETS[1], LEFT_RIGHT_OFFSETS[0]]
        meta["erd_channels"] = [d.names[i] for i in order]
    cols = {"x_m": d.x}
    cols.update({name: d.z[i] for name, i in zip(names, order)})
    return cols, meta


# ----------------------------------------------------------------------------
# Writing
# ----------------------------------------------------------------------------

def _fixed(entries: Sequence[str], width: int, what: str) -> str:
    out = []
    for e in entries:
        e = str(e)
        if len(e) > width or (width == 8 and " " in e) or "\n" in e:
            raise ValueError(f"{what} entries must be at most {width} characters"
                             f"{' without spaces' if width == 8 else ''}; got {e!r}")
        out.append(e.ljust(width))
    return "".join(out).rstrip()


def _header(nchan: int, npts: int, dt: float, storage: str, title: str,
            names: Sequence[str], long_names: Sequence[str], unit: str,
            meta: Mapping[str, Any]) -> str:
    text = json.dumps(dict(meta), separators=(",", ":"), allow_nan=False)
    chunks = [text[i:i + _CHUNK] for i in range(0, len(text), _CHUNK)]
    lines = [
        "ERDFILEV2.00",
        f"{nchan:6d},{npts:8d},{-1:6d},{1:6d},{5:6d},{dt!r:>22},{-1:6d}, {storage}",
        f"TITLE   {' '.join(str(title).split())}",
        f"SHORTNAM{_fixed(names, 8, 'SHORTNAM')}",
        f"LONGNAME{_fixed(long_names, 32, 'LONGNAME')}",
        f"UNITSNAM{_fixed([unit] * nchan, 8, 'UNITSNAM')}",
        "GENNAME Distance",
        "XUNITS  m",
        *(f"HISTORY {_META_TAG} {i:04d} {c}" for i, c in enumerate(chunks)),
        "END",
    ]
    return "\n".join(lines) + "\n"


def write_erd(path: str | os.PathLike[str], z: Any, dx: float, *, x0: float = 0.0,
              names: Sequence[str] | None = None, long_names: Sequence[str] | None = None,
              title: str = "", units: str = "m", storage: str = "TEXT",
              meta: Mapping[str, Any] | None = None) -> Path:
    """Write channels to an ERD file (text, or header + ``.bin`` beside it).

    Both files are written to temporary files in the same folder and renamed
    at the end: a failed write leaves no partial file.

    Parameters
    ----------
    path : path-like
        The ERD header file (conventionally ``.erd``). Binary data goes to
        ``path.with_suffix(".bin")``.
    z : array_like, shape (npts,) or (n_channels, npts)
        Channels, m.
    dx : float
        Sample interval, m (written in ``XUNITS m``).
    x0 : float, default 0
        Abscissa of the first sample, m (stored in the roadsurf metadata).
    names : sequence of str, optional
        Short names (<= 8 characters, no spaces); default ``ch1, ch2, ...``.
    long_names : sequence of str, optional
        Long names (<= 32 characters).
    title : str
    units : {"m", "mm", "cm", "ft", "in", ...}, default "m"
        Unit of the written values (converted from m).
    storage : {"TEXT", "REAL*4", "REAL*8"}, default "TEXT"
        ``REAL*8`` in metres round-trips bit-exactly; ``REAL*4`` rounds to float32.
    meta : mapping, optional
        JSON metadata stored in ``HISTORY roadsurf-meta`` lines.

    Returns
    -------
    Path

    Raises
    ------
    ValueError
        Non-finite data, bad ``dx``, unknown ``units`` or ``storage``, names
        too long or of the wrong count.
    """
    zz = np.atleast_2d(np.asarray(z, dtype=float))
    if zz.ndim != 2 or zz.shape[1] < 1 or not np.all(np.isfinite(zz)):
        raise ValueError(f"z must be a finite array of shape (npts,) or (n_channels, npts); "
                         f"got shape {np.shape(z)}")
    dx = float(dx)
    if not (np.isfinite(dx) and dx > 0):
        raise ValueError(f"dx must be a positive number (m); got {dx!r}")
    storage = str(storage).upper()
    if storage != "TEXT" and storage not in _BINARY:
        raise ValueError(f"storage must be one of TEXT, REAL*4, REAL*8; got {storage!r}")
    ukey = str(units).strip().lower()
    if ukey not in ERD_UNITS:
        raise ValueError(f"units must be a length unit ({', '.join(sorted(ERD_UNITS))}); "
                         f"got {units!r}")
    nchan, npts = zz.shape
    names = list(names) if names is not None else [f"ch{i + 1}" for i in range(nchan)]
    long_names = list(long_names) if long_names is not None else list(names)
    if len(names) != nchan or len(long_names) != nchan:
        raise ValueError(f"names and long_names must have one entry per channel ({nchan}); "
                         f"got {len(names)} and {len(long_names)}")
    md = {**dict(meta or {}), "x0_m": float(x0)}
    header = _header(nchan, npts, dx, storage, title, names, long_names, str(units), md)
    values = zz.T / ERD_UNITS[ukey] if ukey != "m" else zz.T
    p = Path(path)
    bin_path = p.with_suffix(".bin") if storage != "TEXT" else None
    with atomic_paths(p, bin_path) as (tmp, tmp_bin):
        with open(tmp, "w", encoding="latin-1", newline="\n") as fh:
            fh.write(header)
            if storage == "TEXT":
                fh.write("\n".join(" ".join(map(repr, row)) for row in values.tolist()))
                fh.write("\n")
        if tmp_bin is not None:
            np.ascontiguousarray(values, dtype=_BINARY[storage]).tofile(tmp_bin)
    return p


def write_erd_columns(path: str | os.PathLike[str], columns: Mapping[str, np.ndarray],
                      meta: Mapping[str, Any] | None = None) -> Path:
    """Write roadsurf columns (``x_m`` + channels such as ``z_m`` or ``z0_m, z1_m``) as text ERD.

    ``x_m`` must be uniformly spaced (relative deviation 1e-6); it becomes
    ``DT`` and the recorded ``x0``. The column names are recorded so that
    :func:`read_erd_columns` restores them; short names are the column names
    without the ``_m`` suffix.
    """
    cols = dict(columns)
    if "x_m" not in cols:
        raise ValueError(f"ERD files need an x_m column; got {', '.join(cols)}")
    x = np.asarray(cols.pop("x_m"), dtype=float)
    if x.size < 2 or not cols:
        raise ValueError("ERD files need at least 2 samples and one channel besides x_m")
    d = np.diff(x)
    step = (x[-1] - x[0]) / (x.size - 1)
    if np.any(np.abs(d - step) > 1e-6 * step):
        raise ValueError("x_m must be uniformly spaced to be written as ERD (one sample "
                         f"interval DT); steps from {d.min():.6g} to {d.max():.6g} m")
    names = list(cols)
    short = [n[:-2] if n.endswith("_m") else n for n in names]
    md = {**dict(meta or {}), "columns": names}
    title = "roadsurf " + ("profile" if len(names) == 1 else f"{len(names)} tracks")
    return write_erd(path, np.vstack([cols[n] for n in names]), step, x0=float(x[0]),
                     names=short, long_names=[f"{s} elevation" for s in short],
                     title=title, meta=md)
