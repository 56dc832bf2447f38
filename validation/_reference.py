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

__all__ = ["BeamData", "ReferenceResult", "fryba_moving_force", "modal_reference"]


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
