"""Input checks and random-number helpers shared by the whole toolkit.

Every public function validates its arguments with these helpers so that bad
input always raises a :class:`ValueError` whose message names the parameter,
the offending value and what is allowed (the project's error contract).
"""

from __future__ import annotations

import math
from typing import Any, Union

import numpy as np

SeedLike = Union[int, np.random.SeedSequence, np.random.Generator, None]  # noqa: UP007 (runtime alias, py3.10)

__all__ = [
    "SeedLike",
    "as_generator",
    "as_seed_sequence",
    "check_finite_array",
    "check_in",
    "check_positive",
]


def check_positive(name: str, value: Any, *, allow_zero: bool = False,
                   allow_inf: bool = False) -> float:
    """Return ``value`` as a float after checking it is a positive finite number.

    Parameters
    ----------
    name : str
        Parameter name used in the error message.
    value : float
        Value to check.
    allow_zero : bool, optional
        Accept 0.
    allow_inf : bool, optional
        Accept ``+inf``.

    Raises
    ------
    ValueError
        If ``value`` is not a real number, is NaN, negative, zero (unless
        ``allow_zero``) or infinite (unless ``allow_inf``).
    """
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if math.isnan(v):
        raise ValueError(f"{name} must be a finite number, got nan")
    if math.isinf(v) and not (allow_inf and v > 0):
        raise ValueError(f"{name} must be finite, got {v}")
    if v < 0 or (v == 0 and not allow_zero):
        allowed = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be {allowed}, got {v!r}")
    return v


def check_finite_array(name: str, value: Any, *, ndim: int | None = None) -> np.ndarray:
    """Return ``value`` as a float array after checking every entry is finite.

    Parameters
    ----------
    name : str
        Parameter name used in the error message.
    value : array_like
        Values to check.
    ndim : int, optional
        Required number of dimensions.
    """
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of numbers, got {value!r}") from None
    if ndim is not None and a.ndim != ndim:
        raise ValueError(f"{name} must be {ndim}-dimensional, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must contain only finite numbers")
    return a


def check_in(name: str, value: Any, allowed: tuple | list) -> Any:
    """Check that ``value`` is one of ``allowed``; the error lists them."""
    if value not in allowed:
        opts = ", ".join(repr(a) for a in allowed)
        raise ValueError(f"{name} must be one of {opts}; got {value!r}")
    return value


def as_seed_sequence(seed: SeedLike) -> np.random.SeedSequence:
    """Turn any accepted ``seed`` into a :class:`numpy.random.SeedSequence`.

    A :class:`~numpy.random.Generator` is consumed (one 128-bit draw) so that the
    result is reproducible from the generator's state.
    """
    if isinstance(seed, np.random.SeedSequence):
        return seed
    if isinstance(seed, np.random.Generator):
        return np.random.SeedSequence(seed.integers(0, 2**63, size=2).tolist())
    if seed is None:
        return np.random.SeedSequence()
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        if seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed}")
        return np.random.SeedSequence(int(seed))
    raise ValueError(
        f"seed must be an int, a numpy SeedSequence, a numpy Generator or None; got {seed!r}"
    )


def as_generator(seed: SeedLike) -> np.random.Generator:
    """Turn any accepted ``seed`` into a :class:`numpy.random.Generator`.

    A Generator is returned unchanged (its stream continues); anything else is
    converted through :func:`as_seed_sequence` and PCG64.
    """
    if isinstance(seed, np.random.Generator):
        return seed
    return np.random.Generator(np.random.PCG64(as_seed_sequence(seed)))
