"""Independent references for a multi-axle truck: own matrices, own modal decks, solve_ivp.

Written from the equations, sharing no code with :mod:`vbi_backends` (only the vehicle's
published DATA is read, from the library's TOML file):

* :func:`truck_model`: the linear multibody truck from its bodies, springs and tyres
  (the data format of ``vbi_backends/vehicles/data``): each rigid body has a bounce DOF,
  a pitch DOF when it has a pitch inertia and a roll DOF when it has a roll inertia (none
  in the pitch-plane model); a body point ``(x, y)`` moves ``bounce + (x - x_b) pitch +
  y roll`` (m, up +; pitch nose-up +, roll left side up +); a spring between bodies ``a``
  (above) and ``b`` (below) at ``(x, y)`` adds ``k g g^T`` to ``K`` (``g`` the difference of
  the two point rows), a dashpot ``c g g^T`` to ``C``; a tyre at ``(x, y)`` is a row of the
  hub map ``W``. DOFs are measured from static equilibrium on a flat rigid road.
* :class:`ModalDeck`: mass-normalised analytic modes of a simply supported beam
  (:func:`sine_beam`: ``sqrt(2 / (m L)) sin(j pi x / L)``) or of a plate simply supported
  on its four edges (:func:`navier_plate`: Navier's double sine series,
  ``omega_mn = pi^2 (m^2/a^2 + n^2/b^2) sqrt(D / (rho h))``), with modal damping ratios.
* :func:`coupled_reference`: the truck crossing a deck on a sampled road, integrated with
  :func:`scipy.integrate.solve_ivp`; the tyre force ``P = max(0, P0 + kt d + ct d')``,
  ``d = r + u(x_w, y_w) - W q``, the convective term ``v du/dx`` of ``d'`` neglected (the
  modelling choice the backends document), each road line read by linear interpolation
  (slope: linear interpolation of the central-difference gradient), the vehicle at rest at
  ``t = 0`` in static equilibrium on the road under its wheels, the deck at rest.
* :func:`truck_frf`: the rigid-road receptance of the truck to the road under each wheel,
  ``H(w) = (K_t - w^2 M + i w C_t)^-1 W^T diag(kt + i w ct)``.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from importlib import resources

import numpy as np
from numba import njit

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["CoupledReference", "HarmonicRoad", "ModalDeck", "TruckModel", "bessel_coherence",
           "coupled_reference", "harmonic_road", "navier_plate", "rayleigh_ratios",
           "rigid_road_response", "sine_beam", "spectral_variances", "steady_state",
           "truck_frf", "truck_model", "wheel_inputs"]


@dataclass(frozen=True)
class TruckModel:
    """A linear truck model (module docstring).

    Attributes
    ----------
    dofs : tuple of str
        ``"<body>.bounce"``, ``".pitch"``, ``".roll"``.
    M, K, C : ndarray, shape (n, n)
        Mass (kg, kg m^2), suspension stiffness (N/m) and damping (N s/m).
    W : ndarray, shape (n_wheels, n)
        Tyre-base displacement of each wheel from the DOFs.
    kt, ct : ndarray, shape (n_wheels,)
        Tyre stiffness (N/m) and damping (N s/m), per tyre.
    x, y : ndarray, shape (n_wheels,)
        Contact points, m (x from the front axle, forward +; y left +).
    weight : ndarray, shape (n,)
        Generalised weight per unit gravity (body masses on the bounce DOFs), kg.
    """

    dofs: tuple[str, ...]
    M: np.ndarray
    K: np.ndarray
    C: np.ndarray
    W: np.ndarray
    kt: np.ndarray
    ct: np.ndarray
    x: np.ndarray
    y: np.ndarray
    weight: np.ndarray

    @property
    def K_total(self) -> np.ndarray:
        """Suspension plus tyre stiffness on a rigid road, N/m."""
        return self.K + self.W.T @ (self.kt[:, None] * self.W)

    @property
    def C_total(self) -> np.ndarray:
        """Suspension plus tyre damping on a rigid road, N s/m."""
        return self.C + self.W.T @ (self.ct[:, None] * self.W)

    def static_loads(self, gravity: float = 9.81) -> np.ndarray:
        """Static tyre loads on a flat rigid road, N (compressive +), shape (n_wheels,)."""
        qs = np.linalg.solve(self.K_total, -gravity * self.weight)
        return -self.kt * (self.W @ qs)

    def frequencies(self) -> np.ndarray:
        """Undamped natural frequencies on a rigid road, Hz, ascending."""
        import scipy.linalg as sla

        lam = sla.eigh(self.K_total, self.M, eigvals_only=True)
        return np.sqrt(lam) / (2 * math.pi)

    def index(self, dof: str) -> int:
        """Position of DOF ``dof`` (e.g. ``"body.roll"``)."""
        return self.dofs.index(dof)


def truck_model(name: str = "h20_44", planar: bool = False) -> TruckModel:
    """Build the truck ``name`` of the vehicle library from its TOML data (module docstring).

    ``planar=True`` drops every roll DOF (the wheels keep their own rows, so a
    pitch-plane axle is its left and right tyres side by side, reading each its own road).
    Only vehicles of bodies, springs and wheels are supported (no hitches, axle groups).
    """
    text = resources.files("vbi_backends.vehicles").joinpath("data", f"{name}.toml")
    data = tomllib.loads(text.read_text())
    if "hitch" in data or "axle_group" in data:
        raise ValueError(f"truck_model: {name!r} has hitches or axle groups (not supported)")
    bodies = {b["name"]: b for b in data["body"]}
    col: dict[tuple[str, str], int] = {}
    mdiag: list[float] = []
    for b in data["body"]:
        for dof, key in (("bounce", "mass"), ("pitch", "pitch_inertia"),
                         ("roll", "roll_inertia")):
            if key in b and not (planar and dof == "roll"):
                col[(b["name"], dof)] = len(mdiag)
                mdiag.append(float(b[key]))
    n = len(mdiag)

    def row(body: str, x: float, y: float) -> np.ndarray:
        r = np.zeros(n)
        r[col[(body, "bounce")]] = 1.0
        if (body, "pitch") in col:
            r[col[(body, "pitch")]] = x - float(bodies[body].get("x", 0.0))
        if (body, "roll") in col:
            r[col[(body, "roll")]] = y
        return r

    def ys(item: dict) -> list[float]:
        y = item.get("y", 0.0)
        return [float(v) for v in (y if isinstance(y, list) else [y])]

    K, C = np.zeros((n, n)), np.zeros((n, n))
    for s in data["spring"]:
        for y in ys(s):
            g = row(s["a"], s["x"], y) - row(s["b"], s["x"], y)
            K += s["k"] * np.outer(g, g)
            C += s.get("c", 0.0) * np.outer(g, g)
    rows, kt, ct, xw, yw = [], [], [], [], []
    for w in data["wheel"]:
        for y in ys(w):
            rows.append(row(w["body"], w["x"], y))
            kt.append(float(w["kt"]))
            ct.append(float(w.get("ct", 0.0)))
            xw.append(float(w["x"]))
            yw.append(y)
    names = [""] * n
    for (b, dof), i in col.items():
        names[i] = f"{b}.{dof}"
    weight = np.array([mdiag[i] if nm.endswith(".bounce") else 0.0
                       for i, nm in enumerate(names)])
    return TruckModel(tuple(names), np.diag(mdiag), K, C, np.array(rows), np.array(kt),
                      np.array(ct), np.array(xw), np.array(yw), weight)


@dataclass(frozen=True)
class ModalDeck:
    """Analytic, mass-normalised sine modes of a deck (unit modal mass).

    Mode ``j`` is ``amp_j sin(kx_j x) sin(ky_j (y + width/2))`` on ``0 <= x <= length``,
    ``|y| <= width/2`` (deck coordinates, m), zero off the deck; a beam has ``ky = 0`` and
    no lateral factor.

    Attributes
    ----------
    omega, zeta : ndarray, shape (n_modes,)
        Circular frequencies (rad/s) and modal damping ratios.
    kx, ky : ndarray, shape (n_modes,)
        Wavenumbers, rad/m.
    amp : ndarray, shape (n_modes,)
        Amplitudes, 1/sqrt(kg).
    length, width : float
        Deck size, m (``width = inf`` for a beam).
    """

    omega: np.ndarray
    zeta: np.ndarray
    kx: np.ndarray
    ky: np.ndarray
    amp: np.ndarray
    length: float
    width: float = math.inf

    def shapes(self, x: np.ndarray, y: np.ndarray | float = 0.0) -> np.ndarray:
        """Mode shapes at deck points, shape (n_modes, len(x)), 1/sqrt(kg)."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        y = np.broadcast_to(np.asarray(y, dtype=float), x.shape)
        out = self.amp[:, None] * np.sin(np.outer(self.kx, x))
        if math.isfinite(self.width):
            out *= np.where(self.ky[:, None] > 0,
                            np.sin(np.outer(self.ky, y + self.width / 2)), 1.0)
            on = (x >= 0) & (x <= self.length) & (np.abs(y) <= self.width / 2)
        else:
            on = (x >= 0) & (x <= self.length)
        return out * on

    def with_damping(self, zeta: np.ndarray) -> ModalDeck:
        """The same modes with damping ratios ``zeta`` (shape (n_modes,))."""
        return replace(self, zeta=np.broadcast_to(np.asarray(zeta, float), self.omega.shape))


def rayleigh_ratios(omega: np.ndarray, zeta: float, modes: tuple[int, int] = (1, 2)
                    ) -> np.ndarray:
    """Modal ratios ``a0 / (2 w) + a1 w / 2`` of Rayleigh damping ``a0 M + a1 K`` that
    gives ``zeta`` at the (1-based) ``modes`` of ``omega`` (rad/s, ascending)."""
    w1, w2 = omega[modes[0] - 1], omega[modes[1] - 1]
    a = np.array([[1 / (2 * w1), w1 / 2], [1 / (2 * w2), w2 / 2]])
    a0, a1 = np.linalg.solve(a, [zeta, zeta])
    return a0 / (2 * omega) + a1 * omega / 2


def sine_beam(L: float, EI: float, m: float, n_modes: int) -> ModalDeck:
    """Simply supported Euler-Bernoulli beam: ``sqrt(2/(m L)) sin(j pi x/L)``, undamped."""
    j = np.arange(1, n_modes + 1)
    kx = j * math.pi / L
    return ModalDeck(kx**2 * math.sqrt(EI / m), np.zeros(n_modes), kx, np.zeros(n_modes),
                     np.full(n_modes, math.sqrt(2.0 / (m * L))), float(L))


def navier_plate(a: float, b: float, D: float, rho_h: float, n_modes: int,
                 m_max: int = 60) -> ModalDeck:
    """Kirchhoff plate ``a x b`` (m) simply supported on its four edges, bending
    rigidity ``D`` (N m), mass per area ``rho_h`` (kg/m^2): the ``n_modes`` lowest of
    Navier's modes ``(2 / sqrt(rho_h a b)) sin(m pi x / a) sin(n pi (y + b/2) / b)``
    (the plate spans ``y`` in ``[-b/2, b/2]``), ``omega_mn = pi^2 (m^2/a^2 + n^2/b^2)
    sqrt(D / rho_h)``, undamped."""
    mm, nn = np.meshgrid(np.arange(1, m_max + 1), np.arange(1, m_max + 1), indexing="ij")
    om = math.pi**2 * ((mm / a) ** 2 + (nn / b) ** 2) * math.sqrt(D / rho_h)
    order = np.argsort(om.ravel(), kind="stable")[:n_modes]
    return ModalDeck(om.ravel()[order], np.zeros(n_modes), mm.ravel()[order] * math.pi / a,
                     nn.ravel()[order] * math.pi / b,
                     np.full(n_modes, 2.0 / math.sqrt(rho_h * a * b)), float(a), float(b))


@dataclass
class CoupledReference:
    """Dense solution of :func:`coupled_reference` (callables of time, s)."""

    deflection: Callable[..., np.ndarray]
    vehicle: Callable[[np.ndarray], np.ndarray]
    vehicle_acc: Callable[[np.ndarray], np.ndarray]
    contact_force: Callable[[np.ndarray], np.ndarray]
    n_steps: int


@njit(cache=True)
def _state_rates(t, y, xw, yw, v, approach, rx0, rdx, rz, rg, kx, ky, amp, length, width,
                 om2, c2, W, kt, ct, P0, minv, K, C, ab, ph, fv, out, P):  # pragma: no cover
    """Rates of the coupled state ``y = (q_deck, q_truck, q_deck', q_truck')`` into
    ``out``; the contact forces into ``P`` (module docstring); ``ab`` (n_modes,), ``ph``
    (n_modes,) and ``fv`` (n_dof,) are work arrays."""
    nm, nv, nw = kx.size, K.shape[0], kt.size
    nx = rz.shape[1]
    for i in range(nm + nv):
        out[i] = y[nm + nv + i]
    for m in range(nm):
        ab[m] = -om2[m] * y[m] - c2[m] * y[nm + nv + m]
    for w in range(nw):
        xr = xw[w] + v * t
        s = (xr - rx0) / rdx
        i = min(max(math.floor(s), 0), nx - 2)
        f = s - i
        r = rz[w, i] * (1 - f) + rz[w, i + 1] * f
        dr = rg[w, i] * (1 - f) + rg[w, i + 1] * f
        xd = xr - approach
        on = xd >= 0.0 and xd <= length and abs(yw[w]) <= 0.5 * width
        ub, vb = 0.0, 0.0
        ph[:] = 0.0
        if on:
            for m in range(nm):
                ph[m] = amp[m] * math.sin(kx[m] * xd)
                if ky[m] > 0:
                    ph[m] *= math.sin(ky[m] * (yw[w] + 0.5 * width))
                ub += ph[m] * y[m]
                vb += ph[m] * y[nm + nv + m]
        hub, hubv = 0.0, 0.0
        for k in range(nv):
            hub += W[w, k] * y[nm + k]
            hubv += W[w, k] * y[2 * nm + nv + k]
        p = P0[w] + kt[w] * (r + ub - hub) + ct[w] * (dr * v + vb - hubv)
        p = max(p, 0.0)
        P[w] = p
        for m in range(nm):
            ab[m] -= ph[m] * p
    for k in range(nv):
        acc = 0.0
        for w in range(nw):
            acc += W[w, k] * (P[w] - P0[w])
        for j in range(nv):
            acc -= K[k, j] * y[nm + j] + C[k, j] * y[2 * nm + nv + j]
        fv[k] = acc
    for m in range(nm):
        out[nm + nv + m] = ab[m]
    for k in range(nv):
        acc = 0.0
        for j in range(nv):
            acc += minv[k, j] * fv[j]
        out[2 * nm + nv + k] = acc


def coupled_reference(deck: ModalDeck, truck: TruckModel, v: float, approach: float,
                      t_end: float, road_x: np.ndarray | None = None,
                      road_lines: Sequence[np.ndarray] | None = None,
                      lane_offset: float = 0.0, gravity: float = 9.81, rtol: float = 1e-9,
                      max_step: float = 1e-3) -> CoupledReference:
    """Truck crossing a modal deck on a sampled road (module docstring), by DOP853.

    Parameters
    ----------
    deck : ModalDeck
    truck : TruckModel
    v : float
        Speed, m/s (constant).
    approach : float
        Road coordinate of the deck entrance, m; at ``t = 0`` the rearmost wheel is at
        road ``x = 0`` (the backends' rule).
    t_end : float
        Duration, s.
    road_x : ndarray, shape (nx,), optional
        Uniformly spaced road sample positions (road coordinates), m; ``None``: smooth.
    road_lines : sequence of ndarray, one (nx,) per wheel, optional
        The road line each wheel reads (e.g. its track), m.
    lane_offset : float
        Lateral position of the vehicle centre line on the deck, m.
    """
    from scipy.integrate import solve_ivp

    nm, nv, nw = deck.omega.size, truck.M.shape[0], truck.kt.size
    P0 = truck.static_loads(gravity)
    if road_x is None:
        road_x, road_lines = np.array([-1e9, 1e9]), [np.zeros(2)] * nw
    rx = np.asarray(road_x, dtype=float)
    rdx = float(rx[1] - rx[0])
    if not np.allclose(np.diff(rx), rdx, rtol=1e-9, atol=1e-12):
        raise ValueError("road_x must be uniformly spaced")
    rz = np.array([np.asarray(z, dtype=float) for z in road_lines])
    rg = np.gradient(rz, rx, axis=1)
    xw = truck.x - float(truck.x.min())          # road x of each wheel at t = 0
    yw = lane_offset + truck.y
    om2, c2 = deck.omega**2, 2 * deck.zeta * deck.omega
    args = (xw, yw, float(v), float(approach), float(rx[0]), rdx, rz, rg, deck.kx, deck.ky,
            deck.amp, deck.length, deck.width, om2, c2, truck.W, truck.kt, truck.ct, P0,
            np.linalg.inv(truck.M), truck.K, truck.C, np.empty(nm), np.empty(nm),
            np.empty(nv))
    n = 2 * (nm + nv)

    def rates(t: float, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        out, P = np.empty(n), np.empty(nw)
        _state_rates(float(t), np.ascontiguousarray(y), *args, out, P)
        return out, P

    r0 = np.array([np.interp(xw[w], rx, rz[w]) for w in range(nw)])
    y0 = np.zeros(n)
    y0[nm:nm + nv] = np.linalg.solve(truck.K_total, truck.W.T @ (truck.kt * r0))
    sol = solve_ivp(lambda t, y: rates(t, y)[0], (0.0, t_end), y0, method="DOP853",
                    rtol=rtol, atol=1e-12, dense_output=True, max_step=max_step)
    if not sol.success:
        raise RuntimeError(f"reference integration failed: {sol.message}")

    def states(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        tt = np.atleast_1d(np.asarray(t, float))
        return tt, sol.sol(tt)

    def deflection(t: np.ndarray, x: float, y: float = 0.0) -> np.ndarray:
        return deck.shapes(np.array([x]), np.array([y]))[:, 0] @ states(t)[1][:nm]

    def vehicle(t: np.ndarray) -> np.ndarray:
        return states(t)[1][nm:nm + nv].T

    def vehicle_acc(t: np.ndarray) -> np.ndarray:
        tt, s = states(t)
        return np.array([rates(ti, s[:, i])[0][2 * nm + nv:] for i, ti in enumerate(tt)])

    def contact_force(t: np.ndarray) -> np.ndarray:
        tt, s = states(t)
        return np.array([rates(ti, s[:, i])[1] for i, ti in enumerate(tt)])

    return CoupledReference(deflection, vehicle, vehicle_acc, contact_force, int(sol.t.size))


def truck_frf(truck: TruckModel, omega: np.ndarray) -> np.ndarray:
    """Rigid-road receptance of the DOFs to the road under each wheel.

    Returns
    -------
    ndarray, shape (n_omega, n_dof, n_wheels), complex
        ``H(w) = (K_t - w^2 M + i w C_t)^-1 W^T diag(kt + i w ct)`` (m per m of road;
        the DOF response to ``r_w(t) = exp(i w t)`` under wheel ``w``).
    """
    om = np.asarray(omega, dtype=float)
    Kt, Ct = truck.K_total, truck.C_total
    dyn = Kt[None] - om[:, None, None] ** 2 * truck.M[None] + 1j * om[:, None, None] * Ct[None]
    rhs = truck.W.T[None] * (truck.kt + 1j * om[:, None] * truck.ct)[:, None, :]
    return np.linalg.solve(dyn, rhs)


# ---- rigid-road stationary response: harmonic road, steady state, spectral integral ----
def bessel_coherence(n: np.ndarray, b: float) -> np.ndarray:
    """Coherence of parallel lines ``b`` (m) apart on an isotropic surface whose lines
    have the ISO power law ``Gd ~ n^-2`` (DESIGN.md): ``x K1(x)``, ``x = 2 pi n b``."""
    from scipy.special import k1

    x = 2 * math.pi * np.asarray(n, dtype=float) * b
    return np.where(x > 0, x * k1(np.maximum(x, 1e-300)), 1.0)


@dataclass(frozen=True)
class HarmonicRoad:
    """A periodic road of parallel tracks, ``z_j(x) = Re sum_k c[j, k] exp(2 pi i n_k x)``.

    Attributes
    ----------
    n : ndarray, shape (nk,)
        Wavenumbers ``k / period``, cycles/m.
    c : ndarray, shape (n_tracks, nk), complex
        Complex amplitudes, m.
    y : ndarray, shape (n_tracks,)
        Track offsets, m.
    period : float
        m.
    """

    n: np.ndarray
    c: np.ndarray
    y: np.ndarray
    period: float

    def heights(self, x: np.ndarray) -> np.ndarray:
        """Track heights at ``x`` (m), shape (n_tracks, len(x))."""
        e = np.exp(2j * math.pi * np.outer(self.n, np.asarray(x, dtype=float)))
        return (self.c @ e).real


def harmonic_road(gd: Callable[[np.ndarray], np.ndarray], n_min: float, n_max: float,
                  period: float, offsets: Sequence[float],
                  coherence: Callable[[np.ndarray, float], np.ndarray], seed: int
                  ) -> HarmonicRoad:
    """Random-phase periodic tracks with line spectrum ``gd`` (m^3, one-sided) on
    ``[n_min, n_max]`` and the given coherence: per harmonic ``n_k = k / period`` the
    amplitudes are ``sqrt(2 gd(n_k) dn) L_k xi`` with ``L_k`` the Cholesky factor of the
    coherence matrix and ``xi`` unit-modulus random phases (numpy Generator ``seed``)."""
    rng = np.random.default_rng(seed)
    y = np.asarray(offsets, dtype=float)
    dn = 1.0 / period
    k = np.arange(math.ceil(n_min / dn), math.floor(n_max / dn) + 1)
    n = k * dn
    coh = np.ones((n.size, y.size, y.size))
    for i in range(y.size):
        for j in range(i + 1, y.size):
            coh[:, i, j] = coh[:, j, i] = coherence(n, abs(y[j] - y[i]))
    L = np.linalg.cholesky(coh)
    xi = np.exp(2j * math.pi * rng.random((y.size, n.size)))
    c = np.sqrt(2 * gd(n) * dn)[None, :] * np.einsum("kij,jk->ik", L, xi)
    return HarmonicRoad(n, c, y, float(period))


def wheel_inputs(truck: TruckModel, road: HarmonicRoad, lane_offset: float = 0.0
                 ) -> np.ndarray:
    """Complex road amplitude under each wheel at ``t = 0`` (rear wheel at road x = 0),
    shape (n_wheels, nk): the track at the wheel's lateral position, phase-shifted by the
    wheel's road position."""
    xw = truck.x - truck.x.min()
    j = [int(np.argmin(np.abs(road.y - (lane_offset + yy)))) for yy in truck.y]
    if np.max(np.abs(road.y[j] - (lane_offset + truck.y))) > 1e-9:
        raise ValueError("every wheel must run on a track of the road")
    return road.c[j] * np.exp(2j * math.pi * np.outer(xw, road.n))


def steady_state(truck: TruckModel, road: HarmonicRoad, v: float, t: np.ndarray,
                 lane_offset: float = 0.0, sampled_dx: float = 0.0, n_alias: int = 2
                 ) -> dict[str, np.ndarray]:
    """Periodic steady-state response of the truck on the rigid harmonic road, by the FRF.

    ``sampled_dx = h > 0``: the road as a time integrator reads it, sampled every ``h`` m
    and interpolated linearly. The linear interpolant of the samples of a harmonic
    ``c exp(2 pi i n x)`` is exactly ``sum_m c sinc^2(n h + m) exp(2 pi i (n + m/h) x)``
    (the triangle kernel's transform); its slope (the interpolated central difference
    ``i sin(2 pi n h) / h`` of the samples) likewise, with the same factors. The images
    ``|m| <= n_alias`` are kept (the next ones carry < ``(n_max h / n_alias)^2`` of a
    harmonic's amplitude).

    Returns
    -------
    dict
        ``"acc"``: DOF accelerations (nt, n_dof); ``"force"``: dynamic tyre forces
        ``P - P0`` (nt, n_wheels), N.
    """
    rw = wheel_inputs(truck, road, lane_offset)                # (nw, nk)
    h = float(sampled_dx)
    images = range(-n_alias, n_alias + 1) if h > 0 else (0,)
    tt = np.asarray(t, dtype=float)
    acc = np.zeros((tt.size, truck.M.shape[0]))
    force = np.zeros((tt.size, truck.kt.size))
    for m in images:
        n_m = road.n + (m / h if h > 0 else 0.0)
        om = 2 * math.pi * n_m * v
        fac = np.sinc(road.n * h + m) ** 2
        height = rw * fac
        # slope: the interpolated central difference of the samples of each harmonic
        d = (1j * np.sin(2 * math.pi * road.n * h) / h if h > 0
             else 2j * math.pi * road.n)
        # the images of a harmonic sit at x-phase exp(2 pi i m x_w / h) of each wheel
        shift = np.exp(2j * math.pi * np.outer(truck.x - truck.x.min(), n_m - road.n))
        height, slope = height * shift, rw * fac * d * shift
        tyre_in = truck.kt[:, None] * height + truck.ct[:, None] * v * slope
        Kt, Ct = truck.K_total, truck.C_total
        dyn = (Kt[None] - om[:, None, None] ** 2 * truck.M[None]
               + 1j * om[:, None, None] * Ct[None])
        qk = np.linalg.solve(dyn, (truck.W.T @ tyre_in).T[:, :, None])[:, :, 0].T
        e = np.exp(1j * np.outer(om, tt))                      # (nk, nt)
        acc += (((-(om**2)) * qk) @ e).real.T
        hub = truck.W @ qk
        fk = tyre_in - (truck.kt[:, None] + 1j * om[None, :] * truck.ct[:, None]) * hub
        force += (fk @ e).real.T
    return {"acc": acc, "force": force}


def spectral_variances(truck: TruckModel, v: float, gd: Callable[[np.ndarray], np.ndarray],
                       coherence: Callable[[np.ndarray, float], np.ndarray], n_min: float,
                       n_max: float, lane_offset: float = 0.0, n_points: int = 20001,
                       sampled_dx: float = 0.0) -> dict[str, np.ndarray]:
    """Stationary variances of the DOF accelerations and the dynamic tyre forces on a
    random rigid road of tracks with line spectrum ``gd`` and ``coherence``, by the
    spectral integral ``int sum_ww' h_w conj(h_w') Gd(n) gamma(n, |y_w - y_w'|)
    exp(2 pi i n (x_w - x_w')) dn`` over ``[n_min, n_max]`` (composite Simpson, log-spaced
    ``n``), ``h`` the response per unit road under each wheel at ``omega = 2 pi n v``;
    ``sampled_dx > 0``: roads sampled every ``sampled_dx`` m and read by linear
    interpolation (``Gd`` times ``sinc^4(n dx)``, see :func:`steady_state`).

    Returns
    -------
    dict
        ``"acc"`` (n_dof,) in (m/s^2)^2 or (rad/s^2)^2; ``"force"`` (n_wheels,) in N^2.
    """
    from scipy.integrate import simpson

    u = np.linspace(math.log(n_min), math.log(n_max), n_points)
    n = np.exp(u)
    om = 2 * math.pi * n * v
    H = truck_frf(truck, om)                                   # (nk, ndof, nw)
    nw = truck.kt.size
    yw = lane_offset + truck.y
    xw = truck.x - truck.x.min()
    G = np.empty((n.size, nw, nw), dtype=complex)
    for a in range(nw):
        for b in range(nw):
            g = coherence(n, abs(yw[a] - yw[b])) if abs(yw[a] - yw[b]) > 0 else 1.0
            G[:, a, b] = (gd(n) * np.sinc(n * sampled_dx) ** 4 * g
                          * np.exp(2j * math.pi * n * (xw[a] - xw[b])))
    acc_h = -(om**2)[:, None, None] * H                        # (nk, ndof, nw)
    tyre = truck.kt + 1j * om[:, None] * truck.ct              # (nk, nw)
    f_h = tyre[:, :, None] * (np.eye(nw)[None] - np.einsum("wd,kdv->kwv", truck.W, H))

    def var(h: np.ndarray) -> np.ndarray:
        dens = np.einsum("kiw,kwv,kiv->ki", h, G, h.conj()).real * n[:, None]  # dn = n du
        return simpson(dens, x=u, axis=0)

    return {"acc": var(acc_h), "force": var(f_h)}


def rigid_road_response(truck: TruckModel, v: float, road_x: np.ndarray,
                        lines: Sequence[np.ndarray], dt: float, t_end: float
                        ) -> dict[str, np.ndarray]:
    """Time-domain response of the truck on a rigid sampled road (one line per wheel), by
    the exact discretisation of the linear state-space model with first-order hold of the
    road heights and slopes (``scipy.signal.lsim``; lines read linearly, slopes by the
    central-difference gradient, as in :func:`coupled_reference`); the truck starts in
    static equilibrium on the road at ``t = 0``.

    Returns
    -------
    dict
        ``"t"`` (nt,), ``"acc"`` (nt, n_dof), ``"force"`` (nt, n_wheels) dynamic tyre
        forces ``P - P0``.
    """
    from scipy.signal import StateSpace, lsim

    n = truck.M.shape[0]
    nw = truck.kt.size
    minv = np.linalg.inv(truck.M)
    A = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-minv @ truck.K_total, -minv @ truck.C_total]])
    B = np.block([[np.zeros((n, 2 * nw))],
                  [minv @ truck.W.T * truck.kt, minv @ truck.W.T * truck.ct]])
    Cm = np.block([[A[n:]], [np.hstack([-truck.kt[:, None] * truck.W,
                                        -truck.ct[:, None] * truck.W])]])
    D = np.block([[B[n:]], [np.diag(truck.kt), np.diag(truck.ct)]])
    t = np.arange(0.0, t_end + 0.5 * dt, dt)
    xw = truck.x - truck.x.min()
    rx = np.asarray(road_x, dtype=float)
    r = np.array([np.interp(xw[w] + v * t, rx, lines[w]) for w in range(nw)])
    dr = np.array([np.interp(xw[w] + v * t, rx, np.gradient(lines[w], rx)) * v
                   for w in range(nw)])
    x0 = np.zeros(2 * n)
    x0[:n] = np.linalg.solve(truck.K_total, truck.W.T @ (truck.kt * r[:, 0]))
    _, y, _ = lsim(StateSpace(A, B, Cm, D), np.vstack([r, dr]).T, t, X0=x0, interp=True)
    return {"t": t, "acc": y[:, :n], "force": y[:, n:]}
