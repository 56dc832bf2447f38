"""Paths named in a scenario or study file, and the digests of the files they name.

Relative paths resolve against the folder of the file that names them
(:func:`resolve_path`), never against the working directory.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any

__all__ = ["file_digest", "resolve_path"]


def resolve_path(value: Any, base_dir: str | os.PathLike[str] | None, where: str) -> Path:
    """The path ``value`` named in a file, resolved against that file's folder.

    Parameters
    ----------
    value : str or path-like
        The path as written (``~`` is expanded); absolute paths are kept.
    base_dir : path-like or None
        Folder of the file that names the path (``None``: the working directory).
    where : str
        Key name used in the error message.

    Raises
    ------
    ValueError
        If ``value`` is not a non-empty string or path.
    """
    if isinstance(value, bool) or not isinstance(value, (str, os.PathLike)) or not str(value):
        raise ValueError(f"{where} must be a file path (text); got {value!r}")
    p = Path(os.path.expanduser(os.fspath(value)))
    if p.is_absolute() or base_dir is None:
        return p
    return Path(base_dir) / p


def file_digest(path: str | os.PathLike[str], where: str = "file") -> str:
    """SHA-256 of a file's bytes, 64 hex digits.

    Raises
    ------
    ValueError
        If the file cannot be read (the message names ``where``, the path and why).
    """
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError as exc:
        raise ValueError(f"{where}: cannot read {str(path)!r}: "
                         f"{exc.strerror or exc}") from None
