"""Vehicle-borne signals of drive-by monitoring: contact points, residuals, differences.

* :func:`contact_point_from_accelerations`: the contact-point response of every wheel
  rebuilt as an instrumented vehicle would, from the accelerations of its DOFs only
  (body and axle accelerometers; rotations from pairs of them): the accelerations are
  integrated twice (cumulative trapezoid, from rest), the three histories ``a, v, u``
  go through the same zero-phase high-pass (Butterworth, ``order``, ``highpass`` Hz,
  :func:`scipy.signal.sosfiltfilt`) that removes the unknown initial velocity and the
  integration drift, the contact-force changes follow from the vehicle's equations of
  motion ``W^T dP = M a + C v + K u`` (least squares over the DOFs), and the contact
  point is ``W u + e`` with the tyre compression ``k e + c e' = dP``
  (:func:`vbi_backends.result.tyre_compression`). Because every step is linear and
  time-invariant, the result is the high-passed exact contact point
  (:meth:`vbi_backends.Result.contact_point_response`) up to round-off and the
  filter's end effects; frequencies a few times above ``highpass`` are untouched.
* :func:`axle_residual`: the front contact point minus the rear one when the rear
  wheel is where the front wheel was (``t + tau``, tau the time to travel the axle
  spacing): the road elevation, common to both, cancels; the bridge's motion
  ``w(x, t) - w(x, t + tau)`` remains (the two-axle idea of Yang et al. and Kong et al.).
* :func:`left_right_difference`: left minus right contact point of each axle: the
  road's differential (what the left/right coherence of the road controls) plus the
  deck's twist under an eccentric vehicle.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
import scipy.signal as sig

from ..result import Result, contact_model, tyre_compression

__all__ = ["axle_pairs", "axle_residual", "band_pass", "butterworth_sos",
           "contact_point_from_accelerations", "integrate", "left_right_difference",
           "left_right_pairs", "on_deck_window"]


def butterworth_sos(order: int, corner: float | tuple[float, float], btype: str, fs: float
                    ) -> np.ndarray:
    """Second-order sections of a digital Butterworth filter (:func:`scipy.signal.butter`).

    Memoised per process (a drive-by grid designs the same few filters for every
    crossing); each call returns its own copy.

    Parameters
    ----------
    order : int
        Filter order.
    corner : float or (float, float)
        Corner frequency, or the (low, high) band, Hz.
    btype : str
        ``"lowpass"``, ``"highpass"`` or ``"bandpass"``.
    fs : float
        Sampling rate, Hz.

    Returns
    -------
    ndarray, shape (n_sections, 6)
    """
    wn = tuple(float(c) for c in corner) if np.ndim(corner) else float(corner)
    return _butterworth_sos(int(order), wn, str(btype), float(fs)).copy()


@functools.lru_cache(maxsize=64)
def _butterworth_sos(order: int, wn: float | tuple[float, ...], btype: str, fs: float
                     ) -> np.ndarray:
    sos = sig.butter(order, list(wn) if isinstance(wn, tuple) else wn, btype, fs=fs,
                     output="sos")
    sos.flags.writeable = False     # the cached design cannot be changed through a copy
    return sos


def _highpass(x: np.ndarray, dt: float, highpass: float, order: int) -> np.ndarray:
    if highpass <= 0:
        return x
    return sig.sosfiltfilt(butterworth_sos(order, highpass, "highpass", 1.0 / dt), x, axis=0)


def band_pass(x: np.ndarray, dt: float, band: tuple[float, float], order: int = 4
              ) -> np.ndarray:
    """Zero-phase Butterworth band-pass of ``x`` (nt, ...) along axis 0; ``band`` in Hz."""
    lo, hi = float(band[0]), float(band[1])
    if not 0 < lo < hi < 0.5 / dt:
        raise ValueError(f"band must be (low, high) Hz with 0 < low < high < Nyquist "
                         f"{0.5 / dt:g} Hz; got {band!r}")
    return sig.sosfiltfilt(butterworth_sos(order, (lo, hi), "bandpass", 1.0 / dt), x, axis=0)


def integrate(a: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Velocity and displacement (cumulative trapezoid from rest) of accelerations ``a``
    (nt, ...) sampled every ``dt`` s. For a record of the Newmark average-acceleration
    integrator started at rest this reproduces its velocities and displacements."""
    from scipy.integrate import cumulative_trapezoid

    v = cumulative_trapezoid(a, dx=dt, axis=0, initial=0.0)
    return v, cumulative_trapezoid(v, dx=dt, axis=0, initial=0.0)


def contact_point_from_accelerations(res: Result, vehicles: Any, *,
                                     acceleration: np.ndarray | None = None,
                                     dt: float | None = None, highpass: float = 0.2,
                                     order: int = 4) -> np.ndarray:
    """Contact-point response of every wheel from vehicle accelerations (module docstring).

    Parameters
    ----------
    res : Result
        The run (for the vehicles' DOF order and the contact model).
    vehicles : Vehicle or sequence of Vehicle
        As for :meth:`~vbi_backends.Result.contact_point_response`.
    acceleration : ndarray, shape (n, n_vdof), optional
        Measured accelerations of every vehicle DOF (m/s^2, rad/s^2), e.g. from
        :class:`~vbi_backends.driveby.sensors.Accelerometer`; default the recorded ones.
    dt : float, optional
        Their sampling interval, s (default the result's).
    highpass : float
        High-pass corner, Hz (0: none).
    order : int
        Butterworth order of the high-pass.

    Returns
    -------
    ndarray, shape (n, n_wheels)
        Contact-point displacement, m (positive up).
    """
    cm = contact_model(res, vehicles)
    a = res.vehicle_acceleration if acceleration is None else np.asarray(acceleration, float)
    step = res.dt if dt is None else float(dt)
    v, u = integrate(a, step)
    n = a.shape[1]                     # one filter call: the columns are filtered apart
    a, v, u = (np.ascontiguousarray(x) for x in np.split(
        _highpass(np.concatenate([a, v, u], axis=1), step, highpass, order), [n, 2 * n], axis=1))
    rhs = a @ cm.M.T + v @ cm.C.T + u @ cm.K.T                 # (n, n_vdof) = dP @ W
    dp = np.linalg.lstsq(cm.W.T, rhs.T, rcond=None)[0].T       # (n, n_wheels)
    return u @ cm.W.T + tyre_compression(dp, cm.k, cm.c, step)


def on_deck_window(res: Result, wheel: int = 0) -> np.ndarray:
    """Boolean mask (nt,) of the times wheel ``wheel`` is on the deck."""
    return np.asarray(res.on_deck[:, wheel], dtype=bool)


def axle_pairs(res: Result) -> list[tuple[int, int]]:
    """``(front, rear)`` wheel pairs on the same track (equal lateral position, same
    pass), consecutive axles, front first."""
    out = []
    for p in np.unique(res.wheel_pass):
        ws = np.flatnonzero(res.wheel_pass == p)
        for y in np.unique(np.round(res.wheel_y[ws], 9)):
            track = ws[np.isclose(res.wheel_y[ws], y, atol=1e-9)]
            order = track[np.argsort(-res.wheel_x[0, track])]
            out += [(int(order[i]), int(order[i + 1])) for i in range(order.size - 1)]
    return out


def left_right_pairs(res: Result) -> list[tuple[int, int]]:
    """``(left, right)`` wheel pairs of each axle (same pass and longitudinal position,
    ``y`` > and < the axle's centre)."""
    out = []
    for p in np.unique(res.wheel_pass):
        ws = np.flatnonzero(res.wheel_pass == p)
        for x in np.unique(np.round(res.wheel_x[0, ws], 9)):
            axle = ws[np.isclose(res.wheel_x[0, ws], x, atol=1e-9)]
            if axle.size == 2 and res.wheel_y[axle[0]] != res.wheel_y[axle[1]]:
                left, right = sorted(axle, key=lambda w: -res.wheel_y[w])
                out.append((int(left), int(right)))
    return out


def axle_residual(res: Result, cp: np.ndarray, front: int, rear: int) -> np.ndarray:
    """Front contact point minus the rear one at the same road position (module docstring).

    Parameters
    ----------
    res : Result
    cp : ndarray, shape (nt, n_wheels)
        Contact-point responses (exact or rebuilt), m.
    front, rear : int
        Wheel indices on one track (:func:`axle_pairs`).

    Returns
    -------
    ndarray, shape (nt,)
        ``cp[t, front] - cp[t + tau(t), rear]``, m; NaN where the rear wheel has not
        reached the front wheel's position by the end of the record.
    """
    xf, xr = res.wheel_x[:, front], res.wheel_x[:, rear]
    if np.any(np.diff(xr) <= 0):
        raise ValueError("axle_residual needs a vehicle moving forward (+x) at every step")
    t_rear = np.interp(xf, xr, res.t, left=np.nan, right=np.nan)
    rear_there = np.interp(t_rear, res.t, cp[:, rear])
    out = cp[:, front] - rear_there
    out[~np.isfinite(t_rear)] = np.nan
    return out


def left_right_difference(cp: np.ndarray, pairs: list[tuple[int, int]]) -> np.ndarray:
    """Left minus right contact point of each axle pair, shape (nt, n_pairs), m."""
    if not pairs:
        return np.zeros((cp.shape[0], 0))
    left, right = np.array(pairs).T
    return cp[:, left] - cp[:, right]
