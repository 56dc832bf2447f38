"""Any road file back as its type (:func:`read_road`), and profiles and tracks by name.

:func:`read_road` reads every file roadsurf writes (profile and tracks columns
in CSV, NPZ, JSON or ERD; NPZ and OpenCRG surfaces) and returns a
:class:`~roadsurf.Profile`, :class:`~roadsurf.Tracks` or :class:`~roadsurf.Surface`.
The format work is done by :mod:`roadsurf.files` below the data types; this
module sits above them. See docs/profiles.md.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from ..files import (
    FORMATS,
    SURFACE_FORMATS,
    npz_names,
    read_columns,
)
from ..paths import check_input_path, check_suffix
from ..profiles import Profile
from ..surface import Surface
from ..tracks import Tracks

__all__ = ["ROAD_FORMATS", "is_surface_file", "read_profile", "read_road", "read_tracks",
           "write_profile", "write_tracks"]

#: Every suffix :func:`read_road` reads.
ROAD_FORMATS = tuple(dict.fromkeys(FORMATS + SURFACE_FORMATS))


# ----------------------------------------------------------------------------
# Profiles
# ----------------------------------------------------------------------------

def write_profile(path: str | os.PathLike[str], profile: Profile, *,
                  fmt: str | None = None) -> Path:
    """Write a :class:`~roadsurf.Profile` (columns ``x_m,z_m`` + its metadata); see
    :meth:`Profile.save`."""
    if not isinstance(profile, Profile):
        raise ValueError(f"profile must be a roadsurf Profile; got {type(profile).__name__}")
    return profile.save(path, fmt=fmt)


def read_profile(path: str | os.PathLike[str], *, fmt: str | None = None) -> Profile:
    """Read a profile (``x_m,z_m`` columns; metadata restores psd, method, seed).

    Raises
    ------
    ValueError
        See :func:`roadsurf.files.read_columns`; also if the file has fewer than 2 rows.
    """
    return Profile.load(path, fmt=fmt)


# ----------------------------------------------------------------------------
# Tracks
# ----------------------------------------------------------------------------

def write_tracks(path: str | os.PathLike[str], t: Tracks, *, fmt: str | None = None) -> Path:
    """Write tracks: :meth:`Tracks.save` (columns ``x_m, z0_m, ...``; ``# offsets_m: [...]``)."""
    if not isinstance(t, Tracks):
        raise ValueError(f"t must be roadsurf Tracks; got {type(t).__name__}")
    return t.save(path, fmt=fmt)


def read_tracks(path: str | os.PathLike[str], *, offsets: Any = None,
                fmt: str | None = None) -> Tracks:
    """Read tracks: :meth:`Tracks.load` (``offsets`` when the file has no ``offsets_m``)."""
    return Tracks.load(path, offsets=offsets, fmt=fmt)


# ----------------------------------------------------------------------------
# Any road file
# ----------------------------------------------------------------------------

def is_surface_file(path: str | os.PathLike[str], *, fmt: str | None = None) -> bool:
    """Whether :func:`read_road` reads ``path`` as a :class:`~roadsurf.Surface`.

    An OpenCRG file (``.crg``), or an NPZ holding the arrays ``y_m`` and ``z_m`` and no
    track column ``z0_m``; anything else is a profile or tracks file (or refused by
    :func:`read_road`). Only the NPZ's array names are read.

    Parameters
    ----------
    path : path-like
        A road file (a suffix of :data:`ROAD_FORMATS`).
    fmt : str, optional
        Format overriding the suffix (``"npz"`` or ``".npz"``).

    Returns
    -------
    bool

    Raises
    ------
    ValueError
        Unknown suffix, or a missing or unreadable file (as :func:`read_road`).
    """
    kind = check_suffix(path, ROAD_FORMATS, fmt=fmt)
    if kind == ".crg":
        return True
    if kind != ".npz":
        return False
    names = set(npz_names(check_input_path(path)))
    return {"y_m", "z_m"} <= names and "z0_m" not in names


def read_road(path: str | os.PathLike[str], *, offsets: Any = None,
              fmt: str | None = None) -> Profile | Tracks | Surface:
    """Read any road file roadsurf writes and return its type.

    ======================================  ==========================
    content                                 returns
    ======================================  ==========================
    columns ``x_m, z_m`` (CSV, NPZ, JSON)   :class:`~roadsurf.Profile`
    columns ``x_m, z0_m, z1_m, ...``        :class:`~roadsurf.Tracks`
    arrays ``x_m, y_m, z_m`` (NPZ)          :class:`~roadsurf.Surface`
    OpenCRG (``.crg``)                      :class:`~roadsurf.Surface`
    ======================================  ==========================

    Parameters
    ----------
    path : path-like
        ``.csv``, ``.npz``, ``.json`` or ``.crg`` (other suffixes are refused).
    offsets : array_like, optional
        Track offsets (m) for a tracks file without ``offsets_m`` metadata.
    fmt : str, optional
        Format overriding the suffix.

    Raises
    ------
    ValueError
        Naming the file and the cause: unknown suffix, a file that is not of
        its suffix's format (e.g. a CSV text named ``.npz``), missing columns,
        bad values.
    MissingFileError
        If the file does not exist (also a ``ValueError``).

    Examples
    --------
    >>> import roadsurf as rs                                  # doctest: +SKIP
    >>> rs.read_road("tracks.csv")                             # doctest: +SKIP
    Tracks(n_tracks=2, ...)
    """
    kind = check_suffix(path, ROAD_FORMATS, fmt=fmt)
    p = check_input_path(path)
    if is_surface_file(p, fmt=kind):
        return Surface.load(p, fmt=kind)
    c = read_columns(p, fmt=kind)
    if "z0_m" in c.columns:
        return Tracks.from_columns(c, offsets)
    if "z_m" in c.columns:
        return Profile.from_columns(c)
    raise ValueError(f"{p}: not a road file: expected columns x_m,z_m (profile), "
                     f"x_m,z0_m,z1_m,... (tracks) or NPZ arrays x_m,y_m,z_m (surface); found "
                     f"{', '.join(c.names)}")
