"""Files: the one module every roadsurf writer and reader goes through.

The format layer at the bottom of roadsurf's import graph (numpy, the standard
library, :mod:`roadsurf.checks`, :mod:`roadsurf.paths`, :mod:`roadsurf.erd`;
``pyopencrg`` only when a ``.crg`` file is touched): named arrays plus JSON
metadata, knowing nothing of the data types. The data classes
(:class:`~roadsurf.Profile`, :class:`~roadsurf.Tracks`, :class:`~roadsurf.Surface`)
map themselves to arrays + metadata and call this module in their
``save``/``load``; :mod:`roadsurf.io`, above the data types, offers
:func:`~roadsurf.read_road` and the typed functions.

Rules shared by every writer and reader: the format follows the suffix (or
``fmt=``; :func:`check_suffix`): columns :data:`FORMATS` (CSV with ``# key:
JSON`` metadata lines, NPZ with ``__meta__``, JSON, ERD), surfaces
:data:`SURFACE_FORMATS` (NPZ, OpenCRG through ``pyopencrg``); every file is
written atomically (:func:`atomic_path`); errors are ``ValueError`` naming the
file and the cause (line and column for CSV), a missing file a
:class:`MissingFileError`; NPZ is read without pickle; the abscissa column is
strictly increasing and uniform by the rule of :func:`roadsurf.checks.uniform_step`.
See docs/profiles.md ("Files") and docs/surfaces.md (OpenCRG).
"""

from __future__ import annotations

import json
import os
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .checks import is_number, uniform_step
from .erd import read_erd_columns, write_erd_columns
from .paths import atomic_path, check_input_path, check_output_path, check_suffix

__all__ = [
    "CRG_FORMATS",
    "CRG_NAN_MODES",
    "FORMATS",
    "SURFACE_FORMATS",
    "Columns",
    "fill_crg_nan",
    "npz_names",
    "read_arrays",
    "read_columns",
    "read_crg_grid",
    "read_json",
    "to_jsonable",
    "write_arrays",
    "write_columns",
    "write_crg_grid",
    "write_json",
]

#: File formats of columns (profiles, tracks, PSD estimates), by suffix.
FORMATS = (".csv", ".npz", ".json", ".erd")  # .erd: UMTRI ERD text, roadsurf.erd
#: File formats of surfaces, by suffix.
SURFACE_FORMATS = (".crg", ".npz")
#: OpenCRG data formats (pyopencrg): binary float32 / float64, text single / double.
CRG_FORMATS = ("KRBI", "KDBI", "LRFI", "LDFI")
_META_KEY = "__meta__"
_CRG_META_TAG = "roadsurf-meta"
_CRG_CHUNK = 48


# ----------------------------------------------------------------------------
# JSON
# ----------------------------------------------------------------------------

def to_jsonable(value: Any) -> Any:
    """Convert numpy scalars/arrays (recursively, in dicts and lists) to JSON types."""
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    return value


def write_json(path: str | os.PathLike[str], meta: Mapping[str, Any]) -> Path:
    """Write a JSON object (numpy values converted) to ``path`` (``.json``), atomically."""
    p = Path(path)
    check_suffix(p, (".json",))
    text = json.dumps(to_jsonable(dict(meta)), indent=2, allow_nan=False) + "\n"
    with atomic_path(p, "path") as tmp:
        tmp.write_text(text, encoding="utf-8")
    return p


def read_json(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a JSON object (e.g. written by :func:`write_json`).

    Raises
    ------
    ValueError
        If the file is not valid JSON (file, line and cause) or not an object.
    MissingFileError
        If the file does not exist.
    """
    p = check_input_path(path)
    try:
        with open(p, encoding="utf-8") as fh:
            d = json.load(fh)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{p}: line {exc.lineno}: invalid JSON ({exc.msg})") from None
    except UnicodeDecodeError:
        raise ValueError(f"{p}: not a JSON text file (not UTF-8)") from None
    if not isinstance(d, dict):
        raise ValueError(f"{p}: must contain a JSON object, got {type(d).__name__}")
    return d


def _meta_text(meta: Mapping[str, Any] | None) -> tuple[dict[str, Any], str]:
    md = to_jsonable(dict(meta or {}))
    for k in md:
        if ":" in k or "\n" in k or "\r" in k or not k.strip() or k != k.strip():
            raise ValueError(f"metadata keys must be non-empty without ':', newlines or "
                             f"surrounding spaces; got {k!r}")
    try:
        return md, json.dumps(md, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"meta must be JSON-serialisable (finite numbers); {exc}") from None


# ----------------------------------------------------------------------------
# Columns (CSV / NPZ / JSON)
# ----------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class Columns:
    """Columns read from a file.

    Attributes
    ----------
    columns : dict[str, ndarray]
        Column name (with unit suffix, e.g. ``"x_m"``) -> array of shape (nrows,),
        in file order.
    meta : dict
        Metadata (JSON values).
    path : Path or None
        Source file.
    """

    columns: dict[str, np.ndarray]
    meta: dict[str, Any] = field(default_factory=dict)
    path: Path | None = None

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    @property
    def names(self) -> list[str]:
        """Column names in file order."""
        return list(self.columns)


def _check_columns(columns: Mapping[str, Any]) -> dict[str, np.ndarray]:
    if not columns:
        raise ValueError("columns must contain at least one column")
    out: dict[str, np.ndarray] = {}
    size = None
    for name, col in columns.items():
        if (not isinstance(name, str) or not name or name != name.strip()
                or any(c in name for c in ",\n\r#\"")):
            raise ValueError(
                f"column names must be non-empty strings without commas, quotes, '#', "
                f"newlines or surrounding spaces; got {name!r}"
            )
        try:
            a = np.asarray(col, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"column {name!r} must be numbers; got {col!r:.60}") from None
        if a.ndim != 1:
            raise ValueError(f"column {name!r} must be 1-D; got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            k = int(np.argmin(np.isfinite(a)))
            raise ValueError(f"column {name!r} must hold finite numbers (a file with NaN or inf "
                             f"would not read back); row {k} is {a[k]}")
        if size is not None and a.size != size:
            raise ValueError(f"all columns must have the same length; column {name!r} has "
                             f"{a.size}, expected {size}")
        size = a.size
        out[name] = a
    if not size:
        raise ValueError("columns must hold at least one row; got empty columns")
    return out


def write_columns(path: str | os.PathLike[str], columns: Mapping[str, Any],
                  meta: Mapping[str, Any] | None = None, *, fmt: str | None = None) -> Path:
    """Write named columns and metadata to CSV, NPZ or JSON (format from the suffix), atomically.

    Parameters
    ----------
    path : path-like
        Output file (``.csv``, ``.npz`` or ``.json``).
    columns : mapping str -> array_like, each shape (nrows,)
        Column name (with unit suffix, e.g. ``"x_m"``, ``"z0_m"``) -> values.
    meta : mapping, optional
        JSON-serialisable metadata (numpy scalars and arrays are converted).
        Keys must not contain ``:`` or newlines.
    fmt : {".csv", ".npz", ".json"}, optional
        Format, overriding the suffix.

    Returns
    -------
    Path
    """
    p = Path(path)
    kind = check_suffix(p, FORMATS, fmt=fmt)
    cols = _check_columns(columns)
    md, md_text = _meta_text(meta)
    if kind == ".npz" and _META_KEY in cols:
        raise ValueError(f"column name {_META_KEY!r} is reserved for metadata")
    with atomic_path(p, "path") as tmp:
        if kind == ".csv":
            lines = [f"# {k}: {json.dumps(v, allow_nan=False)}" for k, v in md.items()]
            lines.append(",".join(cols))
            as_text = [list(map(repr, c.tolist())) for c in cols.values()]
            lines.extend(",".join(row) for row in zip(*as_text))
            with open(tmp, "w", encoding="utf-8", newline="\n") as fh:
                fh.write("\n".join(lines))
                fh.write("\n")
        elif kind == ".erd":
            write_erd_columns(tmp, cols, md)
        elif kind == ".npz":
            with open(tmp, "wb") as fh:  # a file object: numpy does not append ".npz"
                np.savez(fh, **cols, **{_META_KEY: np.array(md_text)})
        else:
            doc = {"meta": md, "columns": {k: v.tolist() for k, v in cols.items()}}
            with open(tmp, "w", encoding="utf-8") as fh:
                json.dump(doc, fh, allow_nan=False)
    return p


# ----------------------------------------------------------------------------
# Reading columns
# ----------------------------------------------------------------------------

def _parse_csv(p: Path) -> tuple[dict[str, np.ndarray], dict[str, Any], np.ndarray]:
    """Columns, metadata and the 1-based line number of each data row."""
    raw = p.read_bytes()
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        raise ValueError(f"{p}: line {line}: not a UTF-8 text file (byte {raw[exc.start]:#04x} "
                         f"at offset {exc.start}; is it a binary file?)") from None
    lines = text.splitlines()
    meta: dict[str, Any] = {}
    i = 0
    while i < len(lines) and (lines[i].lstrip().startswith("#") or not lines[i].strip()):
        body = lines[i].lstrip()[1:].strip()
        if ":" in body:
            key, _, val = body.partition(":")
            try:
                meta[key.strip()] = json.loads(val.strip())
            except json.JSONDecodeError:
                meta[key.strip()] = val.strip()
        i += 1
    if i == len(lines):
        raise ValueError(f"{p}: no header line (expected column names such as 'x_m,z_m')")
    header_line = i + 1  # 1-based
    names = [c.strip() for c in lines[i].split(",")]
    if any(not c for c in names) or len(set(names)) != len(names):
        raise ValueError(f"{p}: line {header_line}: header must be distinct non-empty column "
                         f"names separated by commas; got {lines[i]!r}")
    body = lines[i + 1:]
    keep = [bool(ln.strip()) and not ln.lstrip().startswith("#") for ln in body]
    if all(keep):
        line_no = np.arange(i + 2, i + 2 + len(body))  # 1-based line numbers
    else:
        line_no = np.flatnonzero(keep) + i + 2
        body = [ln for ln, k in zip(body, keep) if k]
    if not body:
        raise ValueError(f"{p}: no data rows after the header on line {header_line}")
    ncol = len(names)
    try:
        data = np.loadtxt(body, delimiter=",", ndmin=2, dtype=float, comments=None)
        ok = data.shape == (len(body), ncol)
    except ValueError:
        ok = False
    if not ok:
        for lineno, ln in zip(line_no, body):  # slow path: find and name the first bad cell
            cells = ln.split(",")
            if len(cells) != ncol:
                raise ValueError(f"{p}: line {lineno}: expected {ncol} cells "
                                 f"({','.join(names)}), got {len(cells)}") from None
            for name, cell in zip(names, cells):
                try:
                    float(cell)
                except ValueError:
                    raise ValueError(f"{p}: line {lineno}, column {name!r}: {cell.strip()!r} "
                                     f"is not a number") from None
        raise ValueError(f"{p}: could not parse the data rows")  # pragma: no cover
    bad = ~np.isfinite(data)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise ValueError(f"{p}: line {line_no[r]}, column {names[c]!r}: {data[r, c]} is not a "
                         f"finite number")
    cols = {name: np.ascontiguousarray(data[:, j]) for j, name in enumerate(names)}
    return cols, meta, line_no


def _check_abscissa(p: Path, x: np.ndarray, name: str, lines: np.ndarray | None) -> None:
    def where(k: int) -> str:
        return f"line {int(lines[k])}" if lines is not None else f"row {k}"

    if x.size < 2:
        raise ValueError(f"{p}: column {name!r} needs at least 2 rows; got {x.size}")
    d = np.diff(x)
    bad = np.flatnonzero(d <= 0)
    if bad.size:
        k = int(bad[0]) + 1
        raise ValueError(f"{p}: {where(k)}: column {name!r} must be strictly increasing; "
                         f"{x[k]!r} follows {x[k - 1]!r}")
    if uniform_step(x) is None:
        step = (x[-1] - x[0]) / (x.size - 1)
        dev = np.abs(x - (x[0] + np.arange(x.size) * step))
        k = int(np.argmax(dev))
        raise ValueError(f"{p}: {where(k)}: column {name!r} must be uniformly spaced "
                         f"(step {step:.9g}); the sample there is {dev[k] / step:.3g} steps "
                         f"off the uniform grid")


def _load_npz(p: Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """All arrays of an NPZ file (no pickle) and its ``__meta__`` JSON."""
    _check_zip(p)
    try:
        with np.load(p, allow_pickle=False) as f:
            raw = {k: f[k] for k in f.files}
    except ValueError as exc:
        if "pickle" in str(exc):  # an object array
            raise ValueError(f"{p}: not a valid NPZ file (object arrays are never loaded: "
                             f"every array must be numeric)") from None
        raise ValueError(f"{p}: not a valid NPZ file ({exc})") from None
    except Exception as exc:  # zipfile.BadZipFile, OSError, EOFError on a truncated file
        raise ValueError(f"{p}: not a valid NPZ file ({type(exc).__name__}: {exc})") from None
    meta_s = raw.pop(_META_KEY, None)
    meta: Any = {}
    if meta_s is not None:
        try:
            meta = json.loads(str(meta_s))
        except json.JSONDecodeError as exc:
            raise ValueError(f"{p}: array {_META_KEY!r} is not valid JSON ({exc.msg})") from None
    return raw, meta if isinstance(meta, dict) else {}


def _check_zip(p: Path) -> None:
    """An NPZ file is a zip archive: say so (and what the file looks like) when it is not."""
    with open(p, "rb") as fh:
        head = fh.read(64)
    if head[:4] in (b"PK\x03\x04", b"PK\x05\x06"):
        return
    text = bool(head) and all(32 <= c < 127 or c in (9, 10, 13) for c in head)
    looks = "; it is text, e.g. a CSV or JSON file named .npz" if text else ""
    raise ValueError(f"{p}: not a valid NPZ file (an NPZ file is a zip archive of numpy "
                     f"arrays{looks})")


def npz_names(path: str | os.PathLike[str]) -> list[str]:
    """Names of the arrays in an NPZ file (without ``__meta__``), without loading them."""
    p = check_input_path(path)
    _check_zip(p)
    try:
        with np.load(p, allow_pickle=False) as f:
            return [k for k in f.files if k != _META_KEY]
    except Exception as exc:  # zipfile.BadZipFile, OSError, ValueError
        raise ValueError(f"{p}: not a valid NPZ file ({type(exc).__name__}: {exc})") from None


def _npz_columns(p: Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    raw, meta = _load_npz(p)
    cols = {}
    for k, v in raw.items():
        a = np.asarray(v)
        if a.ndim != 1 or not np.issubdtype(a.dtype, np.number):
            raise ValueError(f"{p}: array {k!r} must be a 1-D numeric column; got "
                             f"shape {a.shape}, dtype {a.dtype}")
        a = a.astype(float)
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{p}: column {k!r} row {int(np.argmin(np.isfinite(a)))}: "
                             f"not a finite number")
        cols[k] = a
    return cols, meta


def _json_columns(p: Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    doc = read_json(p)
    if not isinstance(doc.get("columns"), dict):
        raise ValueError(f"{p}: JSON must have a 'columns' object of name -> list of numbers")
    meta = doc.get("meta", {}) if isinstance(doc.get("meta", {}), dict) else {}
    cols = {}
    for k, v in doc["columns"].items():
        try:
            a = np.asarray(v, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{p}: column {k!r} must be a list of numbers") from None
        if a.ndim != 1 or not np.all(np.isfinite(a)):
            raise ValueError(f"{p}: column {k!r} must be a 1-D list of finite numbers")
        cols[k] = a
    return cols, meta


def read_columns(path: str | os.PathLike[str], required: Sequence[str] = (), *,
                 x_column: str | None = "x_m", fmt: str | None = None) -> Columns:
    """Read a CSV, NPZ or JSON file written by :func:`write_columns` (or by another tool).

    Parameters
    ----------
    path : path-like
        Input file.
    required : sequence of str
        Columns that must be present (the error lists those found).
    x_column : str or None, default "x_m"
        Abscissa column, validated as strictly increasing and uniformly spaced
        when present (and then required). None skips the check.
    fmt : {".csv", ".npz", ".json"}, optional
        Format, overriding the suffix.

    Returns
    -------
    Columns

    Raises
    ------
    ValueError
        Missing columns, non-numeric or non-finite cells, ragged rows,
        non-monotonic or non-uniform abscissa, a file that is not of its
        suffix's format; the message names the file and, for CSV, the line.
    MissingFileError
        If the file does not exist.
    """
    p = Path(path)
    kind = check_suffix(p, FORMATS, fmt=fmt)
    check_input_path(p)
    lines = None
    if kind == ".csv":
        cols, meta, lines = _parse_csv(p)
    elif kind == ".erd":
        cols, meta = read_erd_columns(p)
    elif kind == ".npz":
        cols, meta = _npz_columns(p)
    else:
        cols, meta = _json_columns(p)
    sizes = {k: v.size for k, v in cols.items()}
    if len(set(sizes.values())) > 1:
        raise ValueError(f"{p}: columns must all have the same length; got {sizes}")
    need = list(required) + ([x_column] if x_column and x_column not in required else [])
    missing = [c for c in need if c not in cols]
    if missing:
        raise ValueError(f"{p}: missing column(s) {', '.join(missing)}; found "
                         f"{', '.join(cols) or 'none'} (required: {', '.join(need)})")
    if x_column:
        _check_abscissa(p, cols[x_column], x_column, lines)
    return Columns(columns=cols, meta=meta, path=p)


# ----------------------------------------------------------------------------
# Arrays of any shape (NPZ): surfaces
# ----------------------------------------------------------------------------

def write_arrays(path: str | os.PathLike[str], arrays: Mapping[str, Any],
                 meta: Mapping[str, Any] | None = None) -> Path:
    """Write numeric arrays of any shape plus JSON metadata to an NPZ file, atomically.

    Parameters
    ----------
    path : path-like
        Output file (``.npz``).
    arrays : mapping str -> array_like
        Name -> finite numeric array (e.g. ``x_m`` (nx,), ``y_m`` (ny,), ``z_m`` (ny, nx)).
    meta : mapping, optional
        JSON-serialisable metadata, stored as the ``__meta__`` string array.
    """
    p = Path(path)
    check_suffix(p, (".npz",))
    if _META_KEY in arrays:
        raise ValueError(f"array name {_META_KEY!r} is reserved for metadata")
    arrs = {str(k): np.asarray(v, dtype=float) for k, v in arrays.items()}
    _, md_text = _meta_text(meta)
    with atomic_path(p, "path") as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **arrs, **{_META_KEY: np.array(md_text)})
    return p


def read_arrays(path: str | os.PathLike[str],
                required: Sequence[str] = ()) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Read an NPZ file written by :func:`write_arrays` (no pickle).

    Returns
    -------
    (arrays, meta)
        Name -> float array, and the metadata dict.

    Raises
    ------
    ValueError
        Not an NPZ file, a missing required array, a non-numeric or
        non-finite array (the message names the file and the array).
    """
    p = check_input_path(path)
    raw, meta = _load_npz(p)
    missing = [k for k in required if k not in raw]
    if missing:
        raise ValueError(f"{p}: missing arrays {', '.join(missing)} (need "
                         f"{', '.join(required)}; found {', '.join(raw) or 'none'})")
    out = {}
    for k, v in raw.items():
        if not np.issubdtype(v.dtype, np.number):
            raise ValueError(f"{p}: array {k!r} must be numeric; got dtype {v.dtype}")
        a = v.astype(float)
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{p}: array {k!r} has {int(np.sum(~np.isfinite(a)))} "
                             f"non-finite values")
        out[k] = a
    return out, meta


# ----------------------------------------------------------------------------
# OpenCRG grids (pyopencrg)
# ----------------------------------------------------------------------------

def _pyopencrg() -> Any:
    try:
        import pyopencrg
    except ImportError:  # pragma: no cover - the extra is not installed
        raise ValueError(
            "OpenCRG files need the optional package pyopencrg: pip install 'roadsurf-vbi[crg]'"
        ) from None
    return pyopencrg


def _crg_comments(meta: Mapping[str, Any]) -> list[str]:
    """Metadata as numbered ``$CT`` lines (short, space-free JSON chunks)."""
    text = json.dumps(to_jsonable(dict(meta)), separators=(",", ":"), allow_nan=False)
    chunks = [text[i:i + _CRG_CHUNK] for i in range(0, len(text), _CRG_CHUNK)] or [""]
    return ["written by roadsurf (stochastic road surfaces); heights z in m relative to a "
            "straight, flat reference line",
            *(f"{_CRG_META_TAG} {i:04d} {c}" for i, c in enumerate(chunks))]


def _crg_meta(comments: Sequence[str]) -> dict[str, Any]:
    parts = []
    for line in comments:
        s = str(line).strip()
        if s.startswith(_CRG_META_TAG + " "):
            fields = s.split(" ", 2)
            if len(fields) == 3 and fields[1].isdigit():
                parts.append((int(fields[1]), fields[2]))
    if not parts:
        return {}
    try:
        meta = json.loads("".join(c for _, c in sorted(parts)))
    except json.JSONDecodeError:
        return {}
    return meta if isinstance(meta, dict) else {}


def write_crg_grid(path: str | os.PathLike[str], x: np.ndarray, y: np.ndarray, z: np.ndarray,
                   meta: Mapping[str, Any] | None = None, fmt: str = "KRBI") -> Path:
    """Write a height grid as OpenCRG (``.crg``) with ``pyopencrg``, atomically.

    The grid is OpenCRG's elevation grid ``z[u, v]`` relative to a straight,
    flat reference line along x: ``u = x`` (``u_inc = dx``, ``u_start =
    x[0]``), ``v = y`` (positive to the left, as in OpenCRG). ``meta`` is
    stored as JSON in the ``$CT`` comment block.

    Parameters
    ----------
    path : path-like
        Output file (``.crg``).
    x : ndarray, shape (nx,)
        Uniformly spaced longitudinal positions, m.
    y : ndarray, shape (ny,)
        Lateral positions, m.
    z : ndarray, shape (ny, nx)
        Heights, m.
    meta : mapping, optional
        JSON metadata.
    fmt : {"KRBI", "KDBI", "LRFI", "LDFI"}
        Data format: binary float32 (default), binary float64, text single, text double.

    Raises
    ------
    ValueError
        Unknown ``fmt``, suffix other than ``.crg``, non-uniform ``x``,
        unwritable path.
    """
    f = str(fmt).upper() if isinstance(fmt, str) else fmt
    if f not in CRG_FORMATS:
        raise ValueError(f"fmt must be one of {', '.join(CRG_FORMATS)}; got {fmt!r}")
    p = Path(path)
    check_suffix(p, (".crg",))
    dx = uniform_step(x)
    if dx is None:
        d = np.diff(x)
        raise ValueError("x must be uniformly spaced to be written as OpenCRG "
                         f"(steps from {d.min():.6g} to {d.max():.6g} m)")
    check_output_path(p, "path")
    crg = _pyopencrg()
    road = crg.CrgRoad(np.ascontiguousarray(np.asarray(z, dtype=float).T), u_inc=dx,
                       v=np.asarray(y, dtype=float), u_start=float(x[0]),
                       comments=_crg_comments(meta or {}))
    with atomic_path(p, "path") as tmp:
        road.save(str(tmp), fmt=f)
    return p


def read_crg_grid(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                         dict[str, Any]]:
    """Read any OpenCRG file (KRBI, KDBI, LRFI, LDFI): ``(x, y, z, meta)``.

    ``x = u`` (nx,), ``y = v`` (ny,), ``z`` the elevation grid transposed to
    ``(ny, nx)``: heights relative to the reference line (the road
    roughness), without its slope and banking (recorded in
    ``meta["crg_reference"]``). Metadata of :func:`write_crg_grid` is
    restored; ``meta["source_file"]`` is the path.

    NaN cells at the borders of a cross section are filled as OpenCRG's
    modifiers say (:func:`fill_crg_nan`), with a warning saying what was
    filled; ``meta["crg_nan_filled"]`` records it.

    Warns
    -----
    UserWarning
        When NaN cells were filled (how many, where, by which rule).

    Raises
    ------
    ValueError
        A file pyopencrg rejects, or NaN cells that OpenCRG does not fill
        (inside the valid values of a cross section, or a cross section
        without any value).
    MissingFileError
        If the file does not exist.
    """
    p = check_input_path(path)
    crg = _pyopencrg()
    try:
        road = crg.read(str(p))
    except (ValueError, OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{p}: not a readable OpenCRG file ({exc})") from None
    z = np.array(road.z, dtype=float)
    filled = fill_crg_nan(z, road.mods, str(p)) if not np.all(np.isfinite(z)) else None
    meta = _crg_meta(road.comments)
    if filled is not None:
        meta["crg_nan_filled"] = filled
    slope = np.asarray(road.slope, dtype=float)
    banking = np.asarray(road.banking, dtype=float)
    meta["crg_reference"] = {
        "straight": bool(road.is_straight),
        "max_abs_slope": float(np.max(np.abs(slope))) if slope.size else 0.0,
        "max_abs_banking": float(np.max(np.abs(banking))) if banking.size else 0.0,
    }
    meta["source_file"] = str(p)
    return np.asarray(road.u, float), np.asarray(road.v, float), z.T, meta


#: OpenCRG's NaN modes (modifier ``grid_nan_mode``): 0 keep, 1 set to the offset,
#: 2 keep the last valid value of the cross section (plus the offset; the default).
CRG_NAN_MODES = {0: "kept", 1: "set to grid_nan_offset", 2: "last valid value"}


def _crg_nan_rule(mods: Mapping[str, Any] | None, where: str) -> tuple[int, float, str]:
    """``(mode, offset, why)`` of OpenCRG's NaN handling for the modifiers of a file.

    As OpenCRG's C and Matlab APIs: without a ``$ROAD_CRG_MODS`` block the
    default modifiers apply (mode 2, offset 0); a block replaces them all (an
    empty block, or one without ``grid_nan_mode`` / ``grid_nan_offset``,
    keeps the NaN cells; ``grid_nan_offset`` alone means mode 2).
    """
    if mods is None:
        return 2, 0.0, "OpenCRG's default modifiers (the file has no $ROAD_CRG_MODS block)"
    if "grid_nan_mode" not in mods and "grid_nan_offset" not in mods:
        return 0, 0.0, "the file's $ROAD_CRG_MODS block sets no grid_nan_mode"
    raw = mods.get("grid_nan_mode", 2)
    off = mods.get("grid_nan_offset", 0.0)
    if not (is_number(raw) and float(raw) in CRG_NAN_MODES) or not (
            is_number(off) and np.isfinite(float(off))):
        raise ValueError(f"{where}: modifier grid_nan_mode must be 0, 1 or 2 and "
                         f"grid_nan_offset a finite number (m); got {raw!r} and {off!r}")
    return int(raw), float(off), "the file's modifiers"


def fill_crg_nan(z: np.ndarray, mods: Mapping[str, Any] | None,
                 where: str = "OpenCRG grid") -> dict[str, Any]:
    """Fill, in place, the NaN cells of an OpenCRG grid as OpenCRG's modifiers say.

    OpenCRG (``grid_nan_mode`` / ``grid_nan_offset``, ASAM OpenCRG 1.2 C and
    Matlab APIs, ``crg_mods``): NaN cells may lie only at the right and
    left borders of a cross section; mode 2 (the default) gives them the
    last valid value of the cross section plus ``grid_nan_offset`` (default
    0), mode 1 the offset itself, mode 0 keeps them. A grid must be finite
    here, so where the file keeps NaN cells (mode 0, or a modifier block
    without a NaN mode) they are filled by the default mode 2 and the
    warning says so.

    Parameters
    ----------
    z : ndarray, shape (nu, nv)
        Grid, cross sections in rows (``v`` increasing, right to left).
    mods : mapping or None
        The file's modifiers (None: the file has no modifier block).
    where : str
        The file, for the messages.

    Returns
    -------
    dict
        ``{"cells", "mode", "offset", "rule"}``: what was filled.

    Warns
    -----
    UserWarning
        One line: the number of cells, the first positions, the rule.

    Raises
    ------
    ValueError
        NaN cells inside the valid values of a cross section, or a cross
        section without any valid value (OpenCRG refuses both).
    """
    mode, off, why = _crg_nan_rule(mods, where)
    nan = ~np.isfinite(z)
    valid = ~nan
    has = valid.any(axis=1)
    if not has.all():
        raise ValueError(f"{where}: cross section {int(np.argmin(has))} of the OpenCRG grid "
                         f"has no valid value (OpenCRG refuses it); remove or fill it first")
    right = np.argmax(valid, axis=1)                          # first valid index
    left = z.shape[1] - 1 - np.argmax(valid[:, ::-1], axis=1)  # last valid index
    cols = np.arange(z.shape[1])[None, :]
    border = (cols < right[:, None]) | (cols > left[:, None])
    inner = nan & ~border
    if inner.any():
        i, j = np.argwhere(inner)[0]
        raise ValueError(f"{where}: {int(inner.sum())} NaN cell(s) of the OpenCRG grid lie "
                         f"between valid values of a cross section (first: row {i}, column "
                         f"{j}); OpenCRG fills only the borders: fill the holes first (e.g. "
                         f"pyopencrg CrgRoad.fill_holes)")
    used = 2 if mode == 0 else mode
    rows = np.arange(z.shape[0])[:, None]
    if used == 1:
        z[nan] = off
    else:
        edge = np.where(cols < right[:, None], right[:, None], left[:, None])
        z[nan] = (z[rows, edge] + off)[nan]
    cells = int(nan.sum())
    first = ", ".join(f"({int(i)}, {int(j)})" for i, j in np.argwhere(nan)[:3])
    rule = (f"grid_nan_mode {mode} ({CRG_NAN_MODES[mode]}), offset {off:g} m, by {why}"
            if mode else f"the default grid_nan_mode 2 (last valid value of the cross "
                         f"section), since {why} and NaN cannot be kept")
    warnings.warn(f"{where}: filled {cells} NaN cell(s) of the OpenCRG grid (row, column: "
                  f"{first}{', ...' if cells > 3 else ''}) with {rule}", UserWarning,
                  stacklevel=3)
    return {"cells": cells, "mode": used, "offset": off, "rule": rule}
