"""Surfaces by name: OpenCRG (``.crg``) and NPZ, through :meth:`Surface.save` / ``load``.

The OpenCRG format work (``pyopencrg``, the reference line, the ``$CT``
metadata block) is :func:`roadsurf.files.write_crg_grid` /
:func:`~roadsurf.files.read_crg_grid`; see docs/surfaces.md.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from ..surface import Surface

__all__ = ["read_crg", "read_surface", "write_crg", "write_surface"]


# ----------------------------------------------------------------------------
# Surfaces (NPZ, OpenCRG)
# ----------------------------------------------------------------------------

def _check_surface(surface: Any) -> Surface:
    if not isinstance(surface, Surface):
        raise ValueError(f"surface must be a roadsurf Surface; got {type(surface).__name__}")
    return surface


def write_crg(surface: Surface, path: str | os.PathLike[str], fmt: str = "KRBI") -> Path:
    """Write a surface to an OpenCRG file (``.crg``) with ``pyopencrg``, atomically.

    ``u = x`` (``u_inc = dx``, ``u_start = x[0]``), ``v = y`` (positive to
    the left), heights relative to a straight flat reference line; the
    surface metadata (spectrum, method, seed) goes to the ``$CT`` block and
    is restored by :func:`read_crg` (see :func:`roadsurf.files.write_crg_grid`).

    Parameters
    ----------
    surface : Surface
        Surface with uniformly spaced ``x``.
    path : path-like
        Output file (``.crg``; another suffix is refused).
    fmt : {"KRBI", "KDBI", "LRFI", "LDFI"}, default "KRBI"
        Data format: binary float32 (default; heights rounded to float32, i.e.
        ~1e-9 m on road roughness), binary float64, text single, text double.

    Raises
    ------
    ValueError
        Unknown ``fmt`` or suffix; ``x`` not uniformly spaced; unwritable path.
    """
    return _check_surface(surface).save(path, fmt=".crg", crg_format=fmt)


def read_crg(path: str | os.PathLike[str]) -> Surface:
    """Read an OpenCRG file (any of KRBI, KDBI, LRFI, LDFI) as a :class:`~roadsurf.Surface`.

    ``x = u``, ``y = v`` (positive to the left), ``z`` (ny, nx) the heights
    relative to the reference line (its slope and banking are recorded in
    ``meta["crg_reference"]``); roadsurf metadata is restored.
    """
    return Surface.load(path, fmt=".crg")


def write_surface(path: str | os.PathLike[str], surface: Surface, *,
                  fmt: str | None = None, crg_format: str | None = None) -> Path:
    """Write a surface; the format follows the suffix (``.npz`` or ``.crg``).

    See :meth:`Surface.save`. Written atomically (temporary file + rename).
    """
    return _check_surface(surface).save(path, fmt=fmt, crg_format=crg_format)


def read_surface(path: str | os.PathLike[str], *, fmt: str | None = None) -> Surface:
    """Read a surface written by :func:`write_surface` (``.npz``) or any ``.crg`` file."""
    return Surface.load(path, fmt=fmt)
