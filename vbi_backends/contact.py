"""What a tyre reads: the road elevation and slope under a contact point or patch.

``road`` is duck-typed (no import of roadsurf needed): ``None`` (smooth), a profile-like
object with ``x`` (nx,) and ``z`` (nx,) (one profile under every wheel), or a
tracks/surface-like object with ``x`` (nx,), ``y`` (n_tracks,) and ``z`` (n_tracks, nx)
(m). :func:`road_elevation` reads it, plus the road features, under tyres at road points
``(x, y)``: a point, or the exact average over a patch of length ``L`` and width ``W``
(across lines by :func:`lateral_weights`, else through the road's spectrum,
:mod:`vbi_backends.patch`). The full reading rules are in docs/scenarios.md.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from roadsurf.checks import check_increasing, check_positive

from .features import RoadFeature
from .patch import has_spectrum, lateral_patch_line

__all__ = ["lateral_weights", "road_elevation", "road_kind", "spans_lines"]


def road_kind(road: Any) -> str:
    """The kind of ``road``: ``"none"``, ``"profile"`` or ``"tracks"``; ``ValueError`` when it
    is none of them (module docstring)."""
    if road is None:
        return "none"
    if not (hasattr(road, "x") and hasattr(road, "z")):
        raise ValueError("road must be None, a Profile-like object (x, z) or a Tracks-like "
                         f"object (x, y, z); got {type(road).__name__}")
    x = np.asarray(road.x, dtype=float)
    z = np.asarray(road.z, dtype=float)
    if x.ndim != 1 or len(x) < 2 or not np.all(np.isfinite(x)):
        raise ValueError("road.x must be a 1D increasing array with >= 2 points (m)")
    check_increasing("road.x", x, unit="m")
    if not np.all(np.isfinite(z)):
        raise ValueError("road.z must be finite")
    if z.ndim == 1:
        if z.shape != x.shape:
            raise ValueError(f"road.z must have shape {x.shape}; got {z.shape}")
        return "profile"
    if z.ndim == 2:
        y = np.asarray(getattr(road, "y", None), dtype=float)
        if y.ndim != 1 or z.shape != (len(y), len(x)):
            raise ValueError(f"tracks road needs y (n_tracks,) and z (n_tracks, nx) = "
                             f"({y.size}, {len(x)}); got z {z.shape}")
        if not np.all(np.isfinite(y)):
            raise ValueError("road.y (track offsets) must be finite (m)")
        check_increasing("road.y", y, unit="m, track offsets")
        return "tracks"
    raise ValueError(f"road.z must be 1D (profile) or 2D (tracks); got shape {z.shape}")


def _antiderivative(rx: np.ndarray, rz: np.ndarray, x: np.ndarray,
                    table: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """Integral from ``rx[0]`` to ``x`` of the piecewise-linear interpolant of ``rz``, m^2
    (``table``: ``(diff(rx), cumulative integral at rx)`` of :func:`_cumulative`, when
    already computed for this line)."""
    h, c = table if table is not None else _cumulative(rx, rz)
    i = np.clip(np.searchsorted(rx, x, side="right") - 1, 0, len(rx) - 2)
    s = x - rx[i]
    return c[i] + rz[i] * s + 0.5 * (rz[i + 1] - rz[i]) / h[i] * s**2


def _cumulative(rx: np.ndarray, rz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(diff(rx), trapezoidal integral of rz from rx[0] to each rx)`` (m, m^2)."""
    h = np.diff(rx)
    return h, np.concatenate([[0.0], np.cumsum(0.5 * (rz[1:] + rz[:-1]) * h)])


def _line_elevation(rx: np.ndarray, rz: np.ndarray, x: np.ndarray, length: float
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Elevation and slope of one sampled line at ``x``, averaged over ``length`` (m).

    One rule for both: the point reading is the linear interpolation of the samples
    and of their slopes (:func:`numpy.gradient`, central differences); a patch reads
    the exact moving average of both piecewise-linear lines, so as ``length -> 0`` its
    elevation AND slope tend to the point's (first order in ``length``).
    """
    g = np.gradient(rz, rx)
    if length == 0:
        return np.interp(x, rx, rz), np.interp(x, rx, g)
    a, b = x - 0.5 * length, x + 0.5 * length
    z = (_antiderivative(rx, rz, b) - _antiderivative(rx, rz, a)) / length
    return z, (_antiderivative(rx, g, b) - _antiderivative(rx, g, a)) / length


def spans_lines(ry: np.ndarray, y: float, width: float) -> bool:
    """Whether a patch of width ``width`` (m) at ``y`` has at least two of the road lines
    ``ry`` (m, increasing) inside it, so that :func:`lateral_weights` averages the lines
    across it (else the width is read through :func:`vbi_backends.patch.lateral_patch_line`
    when the road carries its spectrum)."""
    ry = np.asarray(ry, dtype=float)
    if width <= 0 or len(ry) < 2:
        return False
    inside = (ry >= y - 0.5 * width - 1e-12) & (ry <= y + 0.5 * width + 1e-12)
    a, b = max(y - 0.5 * width, ry[0]), min(y + 0.5 * width, ry[-1])
    return bool(np.count_nonzero(inside) >= 2 and b > a)


def lateral_weights(ry: np.ndarray, y: float, width: float = 0.0) -> np.ndarray:
    """Weights of the road lines ``ry`` (m, increasing) for the road under a tyre at ``y``.

    A point (``width = 0``) reads the lines linearly interpolated at ``y``. A patch
    of width ``W`` reads the AVERAGE of that piecewise-linear lateral interpolant
    over ``[y - W/2, y + W/2]`` intersected with ``[ry[0], ry[-1]]`` (exact: the
    trapezoidal rule on the breakpoints) when at least two lines lie inside the
    patch; otherwise (lines farther apart than the patch, e.g. tracks only at
    the wheel paths) the interpolant at ``y``: averaging across lines metres apart
    would mix in road the tyre never touches.

    Returns
    -------
    ndarray, shape (n_lines,)
        Non-negative weights summing to 1.
    """
    ry = np.asarray(ry, dtype=float)
    out = np.zeros(len(ry))
    if len(ry) == 1:
        out[0] = 1.0
        return out
    a, b = max(y - 0.5 * width, ry[0]), min(y + 0.5 * width, ry[-1])
    if spans_lines(ry, y, width):
        pts = np.unique(np.concatenate([[a, b], ry[(ry > a) & (ry < b)]]))
        tw = np.zeros(len(pts))
        tw[:-1] += 0.5 * np.diff(pts)
        tw[1:] += 0.5 * np.diff(pts)
        tw /= b - a
    else:
        pts, tw = np.array([y]), np.ones(1)
    j = np.clip(np.searchsorted(ry, pts, side="right") - 1, 0, len(ry) - 2)
    wy = np.clip((pts - ry[j]) / (ry[j + 1] - ry[j]), 0.0, 1.0)
    np.add.at(out, j, tw * (1 - wy))
    np.add.at(out, j + 1, tw * wy)
    return out


def _check_road_range(road: Any, kind: str, x: np.ndarray, y: np.ndarray,
                      length: float) -> None:
    rx = np.asarray(road.x, dtype=float)
    lo, hi = rx[0], rx[-1]
    h = 0.5 * length
    if x.size and (x.min() - h < lo - 1e-9 or x.max() + h > hi + 1e-9):
        what = f" (tyre patch {length:g} m long)" if length > 0 else ""
        raise ValueError(f"road covers x in [{lo:g}, {hi:g}] m but the wheels need "
                         f"[{x.min() - h:g}, {x.max() + h:g}] m{what}: road too short "
                         f"(Scenario.road_extent() gives the range a run needs)")
    if kind == "tracks":
        ry = np.asarray(road.y, dtype=float)
        tol = 1e-6
        if y.size and (y.min() < ry[0] - tol or y.max() > ry[-1] + tol):
            raise ValueError(f"road tracks cover y in [{ry[0]:g}, {ry[-1]:g}] m but a wheel "
                             f"runs at y in [{y.min():g}, {y.max():g}] m: give tracks at "
                             f"the wheel paths (lane_offset + wheel y)")


def _bump_fraction(b: RoadFeature, y: np.ndarray, width: float) -> np.ndarray:
    """Fraction of a tyre patch of width ``width`` at ``y`` inside the bump's lateral extent."""
    if width == 0:
        return ((y >= b.y_min) & (y <= b.y_max)).astype(float)
    lo = np.maximum(y - 0.5 * width, b.y_min)
    hi = np.minimum(y + 0.5 * width, b.y_max)
    return np.clip(hi - lo, 0.0, None) / width


def road_elevation(road: Any, bumps: Sequence[RoadFeature], x: np.ndarray, y: np.ndarray,
                   envelopment: float = 0.0, width: float = 0.0
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Road elevation (m) and slope dz/dx (-) under tyres at road points ``(x, y)`` (m).

    Profiles and tracks are interpolated linearly in x (point slope from
    :func:`numpy.gradient` of the profile), tracks linearly in y. A tyre contact
    patch of length ``envelopment = L`` and width ``width = W`` (m) reads the
    AVERAGE of the road over ``[x - L/2, x + L/2] x [y - W/2, y + W/2]``: exact
    moving average of the piecewise-linear lines along x (slope: the same moving
    average of the interpolated point slope, so a vanishing patch reads the point),
    lateral average by :func:`lateral_weights` across lines inside
    the patch, else by :func:`vbi_backends.patch.lateral_patch_line` on the line under
    the tyre when the road carries its spectrum (``road.psd``); bumps are
    averaged the same way (closed-form integrals; over the part of the patch
    inside their lateral extent).

    Parameters
    ----------
    road : None, Profile-like or Tracks-like
    bumps : sequence of RoadFeature
        Bumps, joint steps and gaps, settlement dips; a sharp one (a step or gap)
        with ``envelopment = 0`` is a ``ValueError`` (:meth:`RoadFeature.check_contact`).
    x, y : array_like, same shape
        Road coordinates of the patch centres, m.
    envelopment : float
        Patch length ``L``, m, >= 0 (0: point / line contact).
    width : float
        Patch width ``W``, m, >= 0.

    Returns
    -------
    z, dz : ndarray, shape of ``x``
        m and -.
    """
    x = np.asarray(x, dtype=float)
    y = np.broadcast_to(np.asarray(y, dtype=float), x.shape)
    length = check_positive("envelopment (tyre patch length)", envelopment, allow_zero=True)
    width = check_positive("tyre patch width", width, allow_zero=True)
    kind = road_kind(road)
    z = np.zeros(x.shape)
    dz = np.zeros(x.shape)
    if kind != "none":
        _check_road_range(road, kind, x, y, length)
        rx = np.asarray(road.x, dtype=float)
        rz = np.atleast_2d(np.asarray(road.z, dtype=float))
        ry = np.asarray(road.y, dtype=float) if kind == "tracks" else np.zeros(1)
        steps = np.diff(rx)
        filterable = (width > 0 and has_spectrum(road)
                      and float(np.ptp(steps)) <= 1e-9 * float(steps[0]))
        for yy in np.unique(y):
            sel = y == yy
            wts = lateral_weights(ry, float(yy), width)
            k = np.flatnonzero(wts)
            # one line: its weight is 1; several: the weighted line (both readings are
            # linear in the line, so this equals the weighted readings to round-off)
            line = rz[k[0]] if k.size == 1 and wts[k[0]] == 1.0 else wts[k] @ rz[k]
            if filterable and not spans_lines(ry, float(yy), width):
                line = lateral_patch_line(line, float(steps[0]), road.psd, width)
            a, b = _line_elevation(rx, line, x[sel], length)
            z[sel] += a
            dz[sel] += b
    for b in bumps:
        b.check_contact(length)
        frac = _bump_fraction(b, y, width)
        bz, bd = b.elevation(x) if length == 0 else b.mean_elevation(x, length)
        z += frac * bz
        dz += frac * bd
    return z, dz
