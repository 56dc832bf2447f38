"""Input checks, resource guards and random-number helpers shared by the whole toolkit.

Public and at the bottom of the import graph (numpy and the standard library
only), so that every roadsurf module and ``vbi_backends`` use the same checks.
Every public function validates its arguments with these helpers so that bad
input always raises a :class:`ValueError` whose message names the parameter,
the offending value and what is allowed (the project's error contract).

Contents
--------
Scalars and arrays
    :func:`check_positive`, :func:`check_int`, :func:`check_range`,
    :func:`check_finite_array`, :func:`check_in`, :func:`check_hht_alpha`,
    :func:`check_increasing` (the one message of a non-increasing sequence),
    :func:`is_number` (strings, bytes and bools are not numbers).
Uniform sampling
    :data:`UNIFORM_RTOL`, :func:`uniform_step`, :func:`check_uniform`,
    :func:`check_uniform_profile`: the ONE
    test of "is x uniformly spaced?" (every sample within ``UNIFORM_RTOL * dx``
    of the uniform grid ``x[0] + i dx``).
Memory guard
    :func:`memory_limit`, :func:`check_memory` and the estimators
    :func:`profile_bytes`, :func:`tracks_bytes`, :func:`surface_bytes`,
    :func:`points_bytes`: huge requests are refused with one line (points,
    bytes, the limit and how to change it) BEFORE anything is allocated.
Seeds
    :data:`SeedLike`, :func:`as_seed_sequence`, :func:`as_generator`.
"""

from __future__ import annotations

import math
import os
from typing import Any, Union

import numpy as np

SeedLike = Union[int, np.random.SeedSequence, np.random.Generator, None]  # noqa: UP007 (runtime alias, py3.10)

__all__ = [
    "MEMORY_FRACTION",
    "MEMORY_LIMIT",
    "MEMORY_LIMIT_ENV",
    "MEMORY_UNITS",
    "UNIFORM_RTOL",
    "MemoryLimitError",
    "SeedLike",
    "as_generator",
    "as_seed_sequence",
    "available_memory",
    "check_finite_array",
    "check_hht_alpha",
    "check_in",
    "check_increasing",
    "check_int",
    "check_memory",
    "check_positive",
    "check_range",
    "check_uniform",
    "check_uniform_profile",
    "format_bytes",
    "is_number",
    "memory_limit",
    "parse_memory_limit",
    "points_bytes",
    "profile_bytes",
    "seed_record",
    "surface_at_bytes",
    "surface_bytes",
    "tracks_bytes",
    "uniform_step",
]

#: Allowed deviation of a sample from the uniform grid ``x[0] + i dx``, relative to ``dx``.
UNIFORM_RTOL = 1e-6


def is_number(value: Any) -> bool:
    """True if ``value`` is a real number for the checks: not a string, bytes or bool.

    ``float("200")`` and ``float(True)`` succeed in Python, so a number typed
    as text or a flag passed by mistake would otherwise pass every check.
    Numpy scalars (``np.float64``, ``np.int32``) and 0-d numeric arrays are
    numbers; ``np.bool_`` and numpy strings are not.
    """
    if isinstance(value, (bool, np.bool_, str, bytes, bytearray)):
        return False
    if isinstance(value, np.ndarray):
        return value.ndim == 0 and value.dtype.kind in "iufc"
    return True


def _short(value: Any, limit: int = 60) -> str:
    """``repr(value)``, cut to ``limit`` characters (an array in a message)."""
    r = repr(value)
    return r if len(r) <= limit else r[: limit - 5] + " ...>"


def _as_number(name: str, value: Any, allowed: str) -> float:
    """``float(value)``, refusing strings, bytes, bools and non-numbers with one message."""
    if not is_number(value):
        raise ValueError(f"{name} must be {allowed}, got {_short(value)} "
                         f"({type(value).__name__}, not a number)")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {allowed}, got {_short(value)}") from None


def _holds_non_number(value: Any) -> bool:
    """True if an array-like is or holds strings, bytes or bools (nested lists scanned)."""
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "USb":
            return True
        if value.dtype.kind != "O":
            return False
        return any(not is_number(v) for v in value.ravel())
    if isinstance(value, (list, tuple)):
        return any(_holds_non_number(v) if isinstance(v, (list, tuple, np.ndarray))
                   else not is_number(v) for v in value)
    return not is_number(value)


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
        If ``value`` is not a real number (strings, bytes and bools are
        refused, see :func:`is_number`), is NaN, negative, zero (unless
        ``allow_zero``) or infinite (unless ``allow_inf``).
    """
    allowed = ">= 0" if allow_zero else "> 0"
    v = _as_number(name, value, f"a number {allowed}")
    if math.isnan(v):
        raise ValueError(f"{name} must be a finite number, got nan")
    if math.isinf(v) and not (allow_inf and v > 0):
        raise ValueError(f"{name} must be finite, got {v}")
    if v < 0 or (v == 0 and not allow_zero):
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

    Raises
    ------
    ValueError
        If an entry is a string, bytes or a bool (a bool or string array, or
        such an entry in a list), is NaN or infinite, or the shape is wrong.
    """
    if _holds_non_number(value):
        raise ValueError(f"{name} must be an array of numbers (not strings, bytes or bools), "
                         f"got {_short(value)}")
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of numbers, got {_short(value)}") from None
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


# ----------------------------------------------------------------------------
# More scalar checks
# ----------------------------------------------------------------------------

def seed_record(seed: SeedLike) -> tuple[np.random.Generator, dict[str, Any]]:
    """Generator for ``seed`` (identical to ``as_generator(seed)``) and its metadata.

    The metadata (stored with generated roads) is ``{"entropy": ..., "spawn_key": [...]}``
    of the seed's SeedSequence, or ``{"generator": True}`` for a Generator passed in.
    """
    if isinstance(seed, np.random.Generator):
        return seed, {"generator": True}
    ss = as_seed_sequence(seed)
    rec = {"entropy": int(ss.entropy) if not isinstance(ss.entropy, (list, tuple))
           else [int(e) for e in ss.entropy],
           "spawn_key": [int(k) for k in ss.spawn_key]}
    return as_generator(ss), rec


def check_int(name: str, value: Any, *, minimum: int | None = None,
              maximum: int | None = None) -> int:
    """Return ``value`` as an int after checking it is an integer in ``[minimum, maximum]``.

    ``bool`` and non-integral floats are refused; integral numpy integers are accepted.

    Raises
    ------
    ValueError
        Naming ``name``, the value and the allowed range.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an integer; got {_short(value)} "
                         f"({type(value).__name__})")
    v = int(value)
    if (minimum is not None and v < minimum) or (maximum is not None and v > maximum):
        lo = "-inf" if minimum is None else str(minimum)
        hi = "inf" if maximum is None else str(maximum)
        raise ValueError(f"{name} must be an integer in [{lo}, {hi}]; got {v}")
    return v


def check_range(name: str, value: Any, lo: float, hi: float, *, atol: float = 0.0) -> float:
    """Return ``value`` as a float after checking ``lo - atol <= value <= hi + atol``.

    Raises
    ------
    ValueError
        If ``value`` is not a real number (``bool`` and strings are refused) or
        is outside the closed interval.
    """
    v = _as_number(name, value, f"a number in [{lo:g}, {hi:g}]")
    if not (lo - atol <= v <= hi + atol):
        raise ValueError(f"{name} must be a number in [{lo:g}, {hi:g}]; got {value!r}")
    return v


def check_hht_alpha(name: str, value: Any) -> float:
    """The HHT-alpha parameter of a time integrator: a number in ``[-1/3, 0]``.

    (``0`` is the trapezoidal rule; more negative values damp high frequencies.)
    A rounding margin of 1e-12 admits ``-1/3`` typed as ``-0.3333333333333333``.
    """
    return check_range(name, value, -1.0 / 3.0, 0.0, atol=1e-12)


# ----------------------------------------------------------------------------
# Uniform sampling
# ----------------------------------------------------------------------------

def check_increasing(name: str, x: Any, *, unit: str | None = None, hint: str = "") -> np.ndarray:
    """Return ``x`` as a float array after checking it is strictly increasing.

    The ONE message form of roadsurf for a non-increasing sequence:
    ``"{name} must be strictly increasing ({unit}); {name}[k] = v follows u{hint}"``,
    ``k`` the first index with ``x[k] <= x[k-1]``.

    Parameters
    ----------
    name : str
        Parameter name used in the message.
    x : array_like, shape (n,)
        Values (finite: check them first with :func:`check_finite_array`).
    unit : str, optional
        Unit (and convention) written in parentheses after "increasing", e.g. ``"m"``.
    hint : str, optional
        Appended to the message (e.g. ``"; got [...]; sort them"``).

    Returns
    -------
    ndarray
        ``x`` as floats (the same shape).

    Raises
    ------
    ValueError
        If some ``x[k] <= x[k-1]``.
    """
    xa = np.asarray(x, dtype=float)
    bad = np.flatnonzero(np.diff(xa.ravel()) <= 0)
    if bad.size:
        k = int(bad[0]) + 1
        flat = xa.ravel()
        what = f" ({unit})" if unit else ""
        raise ValueError(f"{name} must be strictly increasing{what}; {name}[{k}] = "
                         f"{float(flat[k])!r} follows {float(flat[k - 1])!r}{hint}")
    return xa


def uniform_step(x: Any, rtol: float = UNIFORM_RTOL) -> float | None:
    """The step of a strictly increasing, uniformly spaced ``x``, else None.

    Uniform means: every sample lies within ``rtol * dx`` of the uniform grid
    ``x[0] + i dx``, ``dx = (x[-1] - x[0]) / (nx - 1)`` (plus 4 ulp of
    ``max |x|`` for the rounding of ``i dx``). Checked in chunks of 65536
    samples, so a long road needs no temporary of the size of ``x``.

    Parameters
    ----------
    x : array_like, shape (nx,)
        Positions, m.
    rtol : float
        Tolerance relative to the step (default :data:`UNIFORM_RTOL`).

    Returns
    -------
    float or None
        ``dx`` (m), or None if ``x`` has fewer than 2 samples, is not
        strictly increasing or not uniform.
    """
    xa = np.asarray(x, dtype=float)
    if xa.ndim != 1 or xa.size < 2:
        return None
    dx = float((xa[-1] - xa[0]) / (xa.size - 1))
    if not dx > 0 or not math.isfinite(dx):
        return None
    tol = rtol * dx + 4.0 * np.spacing(max(abs(float(xa[0])), abs(float(xa[-1]))))
    ch = 1 << 16
    for i0 in range(0, xa.size, ch):
        i1 = min(xa.size, i0 + ch)
        ref = xa[0] + np.arange(i0, i1) * dx
        if not np.max(np.abs(xa[i0:i1] - ref)) <= tol:
            return None
    return dx


def check_uniform(name: str, x: Any, rtol: float = UNIFORM_RTOL) -> float:
    """Return the step of ``x`` after checking it is finite, increasing and uniform.

    See :func:`uniform_step` for the rule.

    Raises
    ------
    ValueError
        Naming ``name``: fewer than 2 samples, NaN/inf, a non-increasing step
        (with its index), or the largest deviation from the uniform grid.
    """
    xa = check_finite_array(name, x, ndim=1)
    if xa.size < 2:
        raise ValueError(f"{name} needs at least 2 samples; got {xa.size}")
    check_increasing(name, xa)
    step = uniform_step(xa, rtol)
    if step is None:
        dx = (xa[-1] - xa[0]) / (xa.size - 1)
        dev = np.abs(xa - (xa[0] + np.arange(xa.size) * dx))
        k = int(np.argmax(dev))
        raise ValueError(f"{name} must be uniformly spaced (every sample within {rtol:g} dx of "
                         f"x[0] + i dx, dx = {dx:.9g}); {name}[{k}] = {float(xa[k])!r} is "
                         f"{dev[k] / dx:.3g} dx off")
    return step


def check_uniform_profile(x: Any, z: Any, min_samples: int = 16) -> tuple[np.ndarray, np.ndarray,
                                                                          float]:
    """A profile's ``x`` and ``z`` validated for a spectral estimate, and its mean step.

    ``x`` and ``z`` finite, 1-D, of the same shape, at least ``min_samples``
    long; ``x`` strictly increasing and uniformly spaced by the rule of
    :func:`uniform_step` (checked by :func:`check_uniform`).

    Returns
    -------
    x, z : ndarray, shape (nx,)
        As float arrays.
    dx : float
        The mean step ``mean(diff(x))``, m.

    Raises
    ------
    ValueError
        Naming the array and the rule broken.
    """
    x = check_finite_array("x", x, ndim=1)
    z = check_finite_array("z", z, ndim=1)
    if x.shape != z.shape:
        raise ValueError(f"x and z must have the same shape; got {x.shape} and {z.shape}")
    if x.size < min_samples:
        raise ValueError(f"a profile needs at least {min_samples} samples; got {x.size}")
    check_uniform("x", x)
    return x, z, float(np.mean(np.diff(x)))


# ----------------------------------------------------------------------------
# Memory guard
# ----------------------------------------------------------------------------

#: Environment variable overriding the memory limit: bytes (``"8e9"``), with a unit
#: (``"8G"``/``"8GiB"`` binary, ``"500MB"`` SI) or a share of the available memory
#: (``"80%"``); :func:`parse_memory_limit`.
MEMORY_LIMIT_ENV = "ROADSURF_MEMORY_LIMIT"
#: Module setting overriding the limit (bytes, or a string as for the variable);
#: None = use the variable, else :data:`MEMORY_FRACTION` of the available memory.
MEMORY_LIMIT: float | str | None = None
#: Default limit: this share of the memory available when the check runs.
MEMORY_FRACTION = 0.5
#: Units of a memory limit (case-insensitive). A bare ``K``/``M``/``G``/``T`` is binary
#: (``8G`` = 8 GiB, the format ``VBI_MEMORY_LIMIT`` always had), ``KiB``..``TiB`` binary,
#: ``kB``..``TB`` SI (``500MB`` = 5e8 bytes); ``B`` or nothing: bytes.
MEMORY_UNITS = {"": 1, "b": 1, "k": 2**10, "m": 2**20, "g": 2**30, "t": 2**40,
                "kib": 2**10, "mib": 2**20, "gib": 2**30, "tib": 2**40,
                "kb": 1e3, "mb": 1e6, "gb": 1e9, "tb": 1e12}


class MemoryLimitError(ValueError, MemoryError):
    """A request that would need more memory than :func:`memory_limit` allows.

    A :class:`ValueError` (bad input: the CLIs print one line and exit 2) and
    a :class:`MemoryError` (code that catches memory exhaustion catches it too).
    """


def available_memory() -> int:
    """Bytes of memory available now: ``MemAvailable`` of /proc/meminfo, else ``os.sysconf``.

    Falls back to the physical memory size, then to 8 GiB if neither is known.
    """
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    for pages in ("SC_AVPHYS_PAGES", "SC_PHYS_PAGES"):
        try:
            n = os.sysconf(pages) * os.sysconf("SC_PAGE_SIZE")
        except (ValueError, OSError, AttributeError):
            continue
        if n > 0:
            return int(n)
    return 8 * 2**30  # pragma: no cover - no way to ask the system


def parse_memory_limit(value: float | str, source: str) -> float:
    """A memory limit in bytes from a number or a string.

    One parser for every memory limit of the package family
    (``ROADSURF_MEMORY_LIMIT``, :data:`MEMORY_LIMIT`, vbi_backends'
    ``VBI_MEMORY_LIMIT``).

    Parameters
    ----------
    value : float or str
        Bytes (``8e9``), a number with a unit of :data:`MEMORY_UNITS`
        (``8G`` or ``8GiB`` binary, ``8GB`` SI; case-insensitive, spaces
        ignored) or a share of :func:`available_memory` (``"80%"``, in (0, 100]).
    source : str
        Where the value comes from (the variable's name), quoted in the error.

    Returns
    -------
    float
        Bytes, > 0.

    Raises
    ------
    ValueError
        Naming ``source``, the value and the accepted formats.
    """
    formats = ("bytes (e.g. 8e9), with a unit (8G or 8GiB binary, 8GB SI; K, M, G, T) or "
               "a share of the available memory (80%)")
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        v = float(value)
    else:
        text = str(value).strip().lower().replace(" ", "")
        if text.endswith("%"):
            try:
                share = float(text[:-1])
            except ValueError:
                share = math.nan
            if not 0 < share <= 100:
                raise ValueError(f"{source} as a share must be in (0, 100] %; got {value!r}")
            return share / 100.0 * available_memory()
        num = text.rstrip("kmgtib")
        unit = text[len(num):]
        try:
            v = float(num) * MEMORY_UNITS[unit]
        except (KeyError, ValueError):
            raise ValueError(f"{source} must be {formats}; got {value!r}") from None
    if not (v > 0 and math.isfinite(v)):
        raise ValueError(f"{source} must be a positive number of bytes ({formats}); "
                         f"got {value!r}")
    return v


def memory_limit() -> tuple[float, str]:
    """The memory limit in bytes and where it comes from (for the error message).

    Order: :data:`MEMORY_LIMIT` (module setting), the environment variable
    :data:`MEMORY_LIMIT_ENV` (``ROADSURF_MEMORY_LIMIT``), else
    :data:`MEMORY_FRACTION` (50 %) of :func:`available_memory`.
    """
    if MEMORY_LIMIT is not None:
        return parse_memory_limit(MEMORY_LIMIT, "roadsurf.checks.MEMORY_LIMIT"), \
            "roadsurf.checks.MEMORY_LIMIT"
    env = os.environ.get(MEMORY_LIMIT_ENV, "").strip()
    if env:
        return parse_memory_limit(env, MEMORY_LIMIT_ENV), MEMORY_LIMIT_ENV
    return MEMORY_FRACTION * available_memory(), \
        f"{MEMORY_FRACTION:.0%} of the available memory"


def format_bytes(n: float) -> str:
    """``n`` bytes as ``"1.5 GiB"`` (from 1 GiB) or ``"12 MiB"``, 3 significant digits."""
    return f"{n / 2**30:.3g} GiB" if n >= 2**30 else f"{n / 2**20:.3g} MiB"


def check_memory(what: str, need: float | tuple[float, float] | None, *,
                 points: float | None = None, hint: str = "") -> None:
    """Refuse a request whose estimated peak memory exceeds :func:`memory_limit`.

    Parameters
    ----------
    what : str
        What would be computed, e.g. ``"profile(length=5e7, dx=0.01)"``.
    need : float, (float, float) or None
        Estimated peak memory in bytes, or ``(bytes, points)`` as returned by
        the estimators (:func:`profile_bytes`, ...). None: nothing to check
        (e.g. the inputs are invalid and the caller's own checks will say so).
    points : float, optional
        Number of output points, quoted in the message.
    hint : str
        What to change, e.g. ``"use a shorter length or a coarser dx"``.

    Raises
    ------
    MemoryLimitError
        One line: what, points, bytes needed, the limit and how to change it.

    Examples
    --------
    >>> check_memory("profile", profile_bytes(psd, 5e7, 0.01))   # doctest: +SKIP
    MemoryLimitError: profile would need 5e+09 points, about 168 GiB of memory; ...
    """
    if need is None:
        return
    if isinstance(need, tuple):
        n_bytes, points = need[0], need[1] if points is None else points
    else:
        n_bytes = float(need)
    limit, source = memory_limit()
    if n_bytes <= limit:
        return
    pts = f"{points:.3g} points, " if points is not None else ""
    msg = (f"{what} would need {pts}about {format_bytes(n_bytes)} of memory; the limit is "
           f"{format_bytes(limit)} ({source}; set {MEMORY_LIMIT_ENV}, e.g. "
           f"{MEMORY_LIMIT_ENV}=80% or =16GiB, to change it)")
    raise MemoryLimitError(msg + (f"; {hint}" if hint else ""))


def _sampling(length: Any, dx: Any) -> tuple[float, float] | None:
    try:
        length_f, dx_f = float(length), float(dx)
    except (TypeError, ValueError):
        return None
    if not (length_f > 0 and dx_f > 0 and math.isfinite(length_f) and math.isfinite(dx_f)):
        return None
    return length_f, dx_f


def _n_min(psd: Any) -> float | None:
    try:
        n_min = float(psd.n_min)
    except (AttributeError, TypeError, ValueError):
        return None
    return n_min if 0 < n_min < math.inf else None


#: Padding of the 1D FFT period in units of 1/n_min (as roadsurf.profiles.FFT_PAD_CYCLES).
_FFT_PAD = 8.0
#: Peak bytes per FFT sample of one profile (see profile_bytes).
_PROFILE_B = 48.0


def profile_bytes(psd: Any, length: Any, dx: Any) -> tuple[float, float] | None:
    """Estimated peak bytes and output points of :func:`roadsurf.profile` (FFT synthesis).

    The period is ``length + 8 / n_min`` (the padding of
    :func:`roadsurf.profiles.fft_grid`), ``n_fft = period / dx`` samples.
    At the peak: complex noise and coefficients on the ``n_fft / 2 + 1``
    bins, the amplitudes, the real FFT output (at a fast FFT length) and the
    returned ``x`` and ``z``: 48 B per FFT sample (measured with
    :mod:`tracemalloc`: 31 B for 2 km, 40-42 B for 20-200 km at 1 cm).

    Returns
    -------
    (bytes, points) or None
        None when the inputs are not valid numbers (the generator's own checks
        then report them).
    """
    s = _sampling(length, dx)
    n_min = _n_min(psd)
    if s is None or n_min is None:
        return None
    length_f, dx_f = s
    n_fft = (length_f + _FFT_PAD / n_min) / dx_f
    return _PROFILE_B * n_fft, length_f / dx_f + 1.0


def tracks_bytes(psd: Any, n_tracks: Any, length: Any, dx: Any, *,
                 matrix: bool = True) -> tuple[float, float] | None:
    """Estimated peak bytes and points of :func:`roadsurf.tracks` (FFT options).

    ``n_tracks`` is a count or the offsets themselves (array_like).

    :func:`profile_bytes` for the first track, 20 B per FFT sample for each
    further one (its noise, coefficients and row of the output), and, with
    ``matrix`` (a coherence matrix per bin: every option but "identical",
    "independent" and "surface"), ``4 n_tracks**2`` B per FFT sample (the
    matrix and its factor, 8 B each per bin). Measured with
    :mod:`tracemalloc` at 20-100 km, 1 cm: 59-61 B per FFT sample for two
    isotropic tracks (estimate 84), 100-103 B for four (estimate 160). The
    transient eigen-repair of an indefinite fitted coherence matrix (three or
    more tracks) needs about three more matrices and is not counted.
    """
    base = profile_bytes(psd, length, dx)
    if isinstance(n_tracks, (int, np.integer)) and not isinstance(n_tracks, bool):
        nt = float(n_tracks)
    else:
        nt = _count(n_tracks)  # the offsets themselves (0 if they are not an array)
    if base is None or not nt >= 1:
        return base
    n_fft = base[0] / _PROFILE_B
    extra = 20.0 * n_fft * (nt - 1.0)
    if matrix and nt > 1:
        extra += 4.0 * nt * nt * n_fft
    return base[0] + extra, base[1] * nt


def points_bytes(n_points: float, n_modes: int = 0) -> tuple[float, float]:
    """Estimated bytes of evaluating a randomization surface at ``n_points`` points.

    The output (8 B per point) plus the point coordinates when broadcast (2 x
    8 B per point) plus the modes (5 x 8 B per mode).
    """
    return 24.0 * n_points + 40.0 * n_modes, float(n_points)


def surface_bytes(psd: Any, length: Any, width: Any, dx: Any, dy: Any = None, *,
                  method: str = "fft", pad: float = 2.0,
                  n_modes: int = 2000,
                  n_outer: float | None = None) -> tuple[float, float] | None:
    """Estimated peak bytes and points of :func:`roadsurf.surface`.

    ``fft``: the output grid (8 B per point, twice: the synthesis and the
    returned copy) plus the wavenumber cells of the half plane
    ``0 <= k1 <= n_max``, ``|k2| <= n_outer`` (the 2D spectrum's outer band,
    default ``n_max``) of the padded periods, ``~ 2 n_max n_outer Lx Ly`` of
    them, at 40 B each (variance 8, complex coefficients 16, one plane of the
    normal draws 8, lateral DFT terms; measured 32-35 B, 83-86 B before the
    plan was computed by blocks and the coefficients in place).
    ``randomization``: :func:`points_bytes` of the grid plus the returned copy
    (measured 17 B per point). Fixed tables (tens of MB) are not counted.
    """
    psd = getattr(psd, "psd", psd)  # an IsotropicSpectrum carries its line spectrum
    s = _sampling(length, dx)
    n_min = _n_min(psd)
    try:
        width_f = float(width)
        dy_f = float(dx if dy is None else dy)
        n_max = float(psd.n_max)
        pad = float(pad)
        n_modes = int(n_modes)
    except (AttributeError, TypeError, ValueError):
        return None
    if s is None or n_min is None or not (width_f > 0 and dy_f > 0 and pad > 0
                                          and 0 < n_max < math.inf):
        return None
    length_f, dx_f = s
    points = (length_f / dx_f + 1.0) * (width_f / dy_f + 1.0)
    if method != "fft":
        return points_bytes(points, n_modes)[0] + 8.0 * points, points
    lx = length_f + pad / n_min
    ly = width_f + pad / n_min
    k_outer = n_max if n_outer is None or not math.isfinite(float(n_outer)) else float(n_outer)
    cells = 2.0 * n_max * max(k_outer, n_max) * lx * ly
    return 16.0 * points + 40.0 * cells, points


def _count(x: Any) -> float:
    try:
        return float(np.size(x))
    except Exception:  # any array-like problem is reported by the caller
        return 0.0


def surface_at_bytes(x: Any, y: Any, grid: bool = True,
                     n_modes: int = 2000) -> tuple[float, float]:
    """Estimated bytes and points of :func:`roadsurf.surface_at` (grid or broadcast)."""
    if grid:
        n = _count(x) * _count(y)
    else:
        try:
            n = float(np.prod(np.broadcast_shapes(np.shape(x), np.shape(y))))
        except ValueError:
            n = 0.0
    return points_bytes(n, n_modes if isinstance(n_modes, (int, np.integer)) else 0)
