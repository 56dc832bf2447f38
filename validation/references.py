"""An independent vehicle-bridge reference: analytic beam modes + a chain vehicle, solve_ivp.

Written from the equations, sharing no code with :mod:`vbi_backends`:

* simply supported Euler-Bernoulli beam (span ``L``, ``EI``, mass ``m`` per length),
  modes ``phi_j = sin(j pi x / L)``, modal mass ``m L / 2``, undamped;
* vehicle: a chain of masses ``masses[0]`` (body) ... ``masses[-1]`` (wheel) joined by
  springs/dashpots ``ks[i], cs[i]`` between mass ``i`` and ``i + 1``; the last mass sits on
  the tyre ``kt, ct`` (for one mass, the tyre is the only spring);
* unilateral Kelvin-Voigt contact ``P = max(0, P0 + kt d + ct d')``, ``d = r + u(x_w) - z_w``
  (the road ``r`` is the bumps; the deck displacement ``u`` is zero off the deck), the
  convective term ``v du/dx`` of ``d'`` neglected, as documented by the backends;
* all DOFs from static equilibrium, the beam at rest, the wheel at ``x0`` (beam coordinate)
  at ``t = 0``, constant speed.

The right-hand side is Lipschitz continuous (the ``max`` is continuous), so DOP853 with
tight tolerances resolves lift-off and landing without event handling.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["BeamData", "ContinuousBeamModes", "ReferenceResult", "continuous_beam_modes",
           "fryba_moving_force", "modal_reference", "moving_force_modal"]


@dataclass(frozen=True)
class BeamData:
    """Simply supported beam: span (m), EI (N m^2), mass per length (kg/m)."""

    L: float
    EI: float
    m: float

    def omega(self, n_modes: int) -> np.ndarray:
        """Circular frequencies of the first ``n_modes`` modes, rad/s."""
        j = np.arange(1, n_modes + 1)
        return (j * math.pi / self.L) ** 2 * math.sqrt(self.EI / self.m)


def fryba_moving_force(beam: BeamData, P: float, v: float, x: float, t: np.ndarray,
                       n_modes: int = 200) -> np.ndarray:
    """Fryba's series for a constant force ``P`` (N, downward) crossing an undamped beam.

    ``w(x, t) = sum_j 2 P / (m L) / (omega_j^2 - Omega_j^2) (sin Omega_j t - Omega_j / omega_j
    sin omega_j t) sin(j pi x / L)``, ``Omega_j = j pi v / L``, for ``0 <= t <= L / v``.

    Returns the displacement at ``x`` POSITIVE UP (m), shape of ``t``.
    """
    t = np.asarray(t, dtype=float)
    j = np.arange(1, n_modes + 1)[:, None]
    om = beam.omega(n_modes)[:, None]
    Om = j * math.pi * v / beam.L
    amp = 2 * P / (beam.m * beam.L) / (om**2 - Om**2)
    w = amp * (np.sin(Om * t) - Om / om * np.sin(om * t)) * np.sin(j * math.pi * x / beam.L)
    return -w.sum(axis=0)


@dataclass
class ReferenceResult:
    """Dense reference solution (callables of time)."""

    deflection: Callable[[np.ndarray, float], np.ndarray]
    vehicle: Callable[[np.ndarray], np.ndarray]
    vehicle_acc: Callable[[np.ndarray], np.ndarray]
    contact_force: Callable[[np.ndarray], np.ndarray]
    t_end: float


def modal_reference(beam: BeamData, masses: Sequence[float], ks: Sequence[float],
                    cs: Sequence[float], kt: float, ct: float, v: float, t_end: float, *,
                    x0: float = 0.0, bumps: Sequence[tuple[float, float, float]] = (),
                    n_modes: int = 20, gravity: float = 9.81, rtol: float = 1e-10,
                    max_step: float = 2e-4) -> ReferenceResult:
    """Solve the coupled problem (module docstring).

    Parameters
    ----------
    beam : BeamData
    masses : sequence of float
        Chain masses from the body (first) to the wheel (last), kg.
    ks, cs : sequence of float
        Springs (N/m) and dashpots (N s/m) between consecutive masses (len(masses) - 1).
    kt, ct : float
        Tyre stiffness and damping.
    v : float
        Speed, m/s.
    t_end : float
        Duration, s.
    x0 : float
        Wheel position at t = 0 in BEAM coordinates, m (negative: on the rigid approach).
    bumps : sequence of (x_centre, height, length)
        Cosine bumps in beam coordinates, m.
    """
    from scipy.integrate import solve_ivp

    nm = int(n_modes)
    om = beam.omega(nm)
    jpi = np.arange(1, nm + 1) * math.pi / beam.L
    mm = np.asarray(masses, dtype=float)
    nv = mm.size
    P0 = float(mm.sum()) * gravity

    def road(x: float) -> tuple[float, float]:
        z, dz = 0.0, 0.0
        for xc, h, ln in bumps:
            s = x - xc
            if abs(s) < 0.5 * ln:
                a = 2 * math.pi * s / ln
                z += 0.5 * h * (1 + math.cos(a))
                dz += -0.5 * h * math.sin(a) * 2 * math.pi / ln
        return z, dz

    def phi(x: float) -> np.ndarray:
        if 0.0 <= x <= beam.L:
            return np.sin(jpi * x)
        return np.zeros(nm)

    def force(t: float, y: np.ndarray) -> float:
        q, z = y[:nm], y[nm:nm + nv]
        qd, zd = y[nm + nv:2 * nm + nv], y[2 * nm + nv:]
        x = x0 + v * t
        ph = phi(x)
        r, dr = road(x)
        d = r + ph @ q - z[-1]
        dd = dr * v + ph @ qd - zd[-1]
        return max(0.0, P0 + kt * d + ct * dd)

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        q, z = y[:nm], y[nm:nm + nv]
        qd, zd = y[nm + nv:2 * nm + nv], y[2 * nm + nv:]
        P = force(t, y)
        ph = phi(x0 + v * t)
        qdd = -om**2 * q - 2.0 / (beam.m * beam.L) * P * ph
        f = np.zeros(nv)
        for i in range(nv - 1):
            s = ks[i] * (z[i] - z[i + 1]) + cs[i] * (zd[i] - zd[i + 1])
            f[i] -= s
            f[i + 1] += s
        f[-1] += P - P0
        return np.concatenate([qd, zd, qdd, f / mm])

    y0 = np.zeros(2 * (nm + nv))
    sol = solve_ivp(rhs, (0.0, t_end), y0, method="DOP853", rtol=rtol, atol=1e-13,
                    dense_output=True, max_step=max_step)
    if not sol.success:
        raise RuntimeError(f"reference integration failed: {sol.message}")

    def deflection(t: np.ndarray, x: float) -> np.ndarray:
        y = sol.sol(np.asarray(t, dtype=float))
        return np.sin(jpi * x) @ y[:nm]

    def vehicle(t: np.ndarray) -> np.ndarray:
        return sol.sol(np.asarray(t, dtype=float))[nm:nm + nv].T

    def vehicle_acc(t: np.ndarray) -> np.ndarray:
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        return np.array([rhs(ti, sol.sol(ti))[2 * nm + nv:] for ti in tt])

    def contact_force(t: np.ndarray) -> np.ndarray:
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        return np.array([force(ti, sol.sol(ti)) for ti in tt])

    return ReferenceResult(deflection, vehicle, vehicle_acc, contact_force, t_end)


# ---- multi-span continuous beam (Henchi et al. moving-load problem) -----------------------
@dataclass(frozen=True)
class ContinuousBeamModes:
    """Analytic modes of a continuous Euler-Bernoulli beam on pinned supports.

    Attributes
    ----------
    stations : ndarray, shape (n_spans + 1,)
        Support positions, m (first at 0).
    EI, m : float
        Uniform bending stiffness (N m^2) and mass per length (kg/m).
    beta : ndarray, shape (n_modes,)
        Wavenumbers, 1/m (``omega = beta^2 sqrt(EI / m)``).
    coef : ndarray, shape (n_modes, n_spans, 4)
        Span coefficients of ``sin b s, cos b s, exp(-b s), exp(-b (L_i - s))`` (local
        coordinate ``s`` from the span's left support), scaled to unit modal mass.
    """

    stations: np.ndarray
    EI: float
    m: float
    beta: np.ndarray
    coef: np.ndarray

    @property
    def omega(self) -> np.ndarray:
        """Circular frequencies, rad/s."""
        return self.beta**2 * math.sqrt(self.EI / self.m)

    def shapes(self, x: np.ndarray, derivative: int = 0) -> np.ndarray:
        """Mode shapes (or their ``derivative``-th x-derivative, 0 or 2) at ``x`` (m),
        shape (n_modes, len(x)); zero off the beam."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        out = np.zeros((self.beta.size, x.size))
        st = self.stations
        for i in range(st.size - 1):
            last = i == st.size - 2
            sel = (x >= st[i]) & ((x <= st[i + 1]) if last else (x < st[i + 1]))
            if not np.any(sel):
                continue
            s = x[sel][None, :] - st[i]
            b = self.beta[:, None]
            span = st[i + 1] - st[i]
            f = _span_basis(b, s, span, derivative)
            out[:, sel] = np.einsum("jk,kjs->js", self.coef[:, i, :], f)
        return out


def _span_basis(b: np.ndarray, s: np.ndarray, span: float, derivative: int) -> np.ndarray:
    """The four span functions (or their derivative / b^k times b^k), shape (4, ...)."""
    e1, e2 = np.exp(-b * s), np.exp(-b * (span - s))
    sn, cs = np.sin(b * s), np.cos(b * s)
    if derivative == 0:
        return np.stack([sn, cs, e1, e2])
    if derivative == 1:
        return b * np.stack([cs, -sn, -e1, e2])
    if derivative == 2:
        return b**2 * np.stack([-sn, -cs, e1, e2])
    raise ValueError(f"derivative must be 0, 1 or 2; got {derivative!r}")


def _continuous_beam_matrix(beta: float, spans: np.ndarray) -> np.ndarray:
    """Boundary / continuity conditions (4 n x 4 n) on the span coefficients (pinned
    supports, zero moment at both ends, slope and moment continuous over the supports)."""
    n = spans.size
    a = np.zeros((4 * n, 4 * n))
    b = np.array([beta])

    def f(i, s, d):
        return _span_basis(b, np.array([s]), spans[i], d)[:, 0] / beta**d

    r = 0
    for i in range(n):
        a[r, 4 * i:4 * i + 4] = f(i, 0.0, 0)
        a[r + 1, 4 * i:4 * i + 4] = f(i, spans[i], 0)
        r += 2
    a[r, 0:4] = f(0, 0.0, 2)
    a[r + 1, 4 * n - 4:] = f(n - 1, spans[-1], 2)
    r += 2
    for i in range(n - 1):
        for d in (1, 2):
            a[r, 4 * i:4 * i + 4] = f(i, spans[i], d)
            a[r, 4 * i + 4:4 * i + 8] = -f(i + 1, 0.0, d)
            r += 1
    return a


def continuous_beam_modes(spans: Sequence[float], EI: float, m: float,
                          n_modes: int) -> ContinuousBeamModes:
    """The lowest ``n_modes`` modes of a continuous beam on pinned supports, by the roots of
    the determinant of the span conditions (Brent's method on a fine scan of ``beta``; the
    span functions use decaying exponentials instead of sinh/cosh, so the matrix stays well
    conditioned at high ``beta``), each mode from the matrix's null vector, normalised to
    unit modal mass by Gauss-Legendre quadrature."""
    from scipy.optimize import brentq

    spans_a = np.asarray(spans, dtype=float)
    stations = np.concatenate([[0.0], np.cumsum(spans_a)])
    lmin = float(spans_a.min())
    # roots are at least ~pi / (2 L_total) apart... scan at 1/50 of the smallest spacing
    step = math.pi / stations[-1] / 50

    def det(bt: float) -> float:
        return float(np.linalg.det(_continuous_beam_matrix(bt, spans_a)))

    roots: list[float] = []
    b0 = 0.5 * math.pi / stations[-1]
    d0 = det(b0)
    while len(roots) < n_modes:
        b1 = b0 + step
        d1 = det(b1)
        if d0 == 0.0 or d0 * d1 < 0:
            roots.append(brentq(det, b0, b1, xtol=1e-14 / lmin, rtol=1e-15))
        b0, d0 = b1, d1
    beta = np.array(roots)
    coef = np.zeros((n_modes, spans_a.size, 4))
    for j, bt in enumerate(beta):
        _, _, vt = np.linalg.svd(_continuous_beam_matrix(bt, spans_a))
        coef[j] = vt[-1].reshape(spans_a.size, 4)
    modes = ContinuousBeamModes(stations, float(EI), float(m), beta, coef)
    # unit modal mass: sum over spans of m int W^2 (Gauss-Legendre, 200 points per span)
    g, w = np.polynomial.legendre.leggauss(200)
    norm = np.zeros(n_modes)
    for i in range(spans_a.size):
        xs = stations[i] + 0.5 * spans_a[i] * (g + 1)
        xs = np.minimum(xs, stations[i + 1] - 1e-12)
        norm += m * 0.5 * spans_a[i] * (modes.shapes(xs) ** 2 @ w)
    return ContinuousBeamModes(stations, float(EI), float(m), beta,
                               coef / np.sqrt(norm)[:, None, None])


def moving_force_modal(modes: ContinuousBeamModes, P: float, v: float, t_end: float,
                       x0: float = 0.0, n_quad: int = 50_001) -> Callable[..., np.ndarray]:
    """A constant force ``P`` (N, downward) moving at ``v`` (m/s) from beam coordinate
    ``x0`` over an undamped beam with the given modes, from rest.

    Each modal coordinate (unit modal mass) obeys ``q_j'' + omega_j^2 q_j = f_j(t) =
    -P W_j(x0 + v t)`` and is evaluated EXACTLY by Duhamel's integral,
    ``q_j(t) = [sin(w t) C_j(t) - cos(w t) S_j(t)] / w`` with ``C_j = int_0^t cos(w tau)
    f_j d tau`` and ``S_j = int_0^t sin(w tau) f_j d tau``, the integrals by cumulative
    Simpson quadrature on ``n_quad`` equal steps ``h`` (error O((w h)^4); on a single
    span against Fryba's 200-mode series the difference is 2.2e-6 of the peak for 2e4 to
    1e5 points: the 40-mode truncation, not the quadrature), then a cubic spline in time.

    Returns
    -------
    callable ``(t, x, derivative=0) -> ndarray (len(t), len(x))``
        Displacement (m, up +) or its second x-derivative at points ``x`` (m), times ``t``.
    """
    from scipy.integrate import cumulative_simpson
    from scipy.interpolate import CubicSpline

    om = modes.omega[:, None]
    tau = np.linspace(0.0, t_end, n_quad)
    f = -P * modes.shapes(x0 + v * tau)                         # (n_modes, n_quad)
    h = tau[1] - tau[0]
    c = cumulative_simpson(np.cos(om * tau) * f, dx=h, axis=1, initial=0.0)
    s_ = cumulative_simpson(np.sin(om * tau) * f, dx=h, axis=1, initial=0.0)
    q = (np.sin(om * tau) * c - np.cos(om * tau) * s_) / om
    spline = CubicSpline(tau, q, axis=1)

    def field(t: np.ndarray, x: np.ndarray, derivative: int = 0) -> np.ndarray:
        return (modes.shapes(x, derivative).T @ spline(np.asarray(t, dtype=float))).T

    return field
