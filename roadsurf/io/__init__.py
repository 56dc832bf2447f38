"""Road data by name, above the data types: :func:`read_road` and typed readers/writers.

:func:`read_road` (:mod:`~roadsurf.io.road`, with the typed profile and tracks
functions) reads any file roadsurf writes and
returns its type; :mod:`~roadsurf.io.crg` reads and writes surfaces (OpenCRG,
NPZ). The data types save and load themselves through the format layer
:mod:`roadsurf.files` (with :mod:`roadsurf.erd`, :mod:`roadsurf.paths`), which
sits below them; nothing below imports this package. See docs/profiles.md.
"""

from __future__ import annotations

from .crg import read_crg, read_surface, write_crg, write_surface
from .road import (
    ROAD_FORMATS,
    is_surface_file,
    read_profile,
    read_road,
    read_tracks,
    write_profile,
    write_tracks,
)

__all__ = [
    "ROAD_FORMATS",
    "is_surface_file",
    "read_crg",
    "read_profile",
    "read_road",
    "read_surface",
    "read_tracks",
    "write_crg",
    "write_profile",
    "write_surface",
    "write_tracks",
]
