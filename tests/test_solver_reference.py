"""The coupled solver against an independent monolithic Newmark integration.

The reference assembles, at every step, the full coupled system of deck and vehicle with
the tyre (``P = P0 + kt d + ct d'``, ``d = r + N u - W q``, always in contact) as one
time-varying linear system ``M X'' + C(t) X' + K(t) X = F(t)`` and integrates it with
Newmark average acceleration by dense solves, the convective term of ``d'`` neglected as
in the solver. The solver instead uses a fixed factor of the deck, influence columns and
a Schur complement: the same discrete equations, so the histories agree to round-off
(required 1e-9 relative: the condition number of the effective matrices is ~1e6).
"""

from __future__ import annotations

import math
import types

import numpy as np
import pytest

from vbi_backends.backends import simulate
from vbi_backends.bridges.deck import slab
from vbi_backends.scenario import Scenario
from vbi_backends.vehicles import quarter_car


def _reference(sc: Scenario, res) -> tuple[np.ndarray, np.ndarray]:
    """Deck output history and contact force from the monolithic integration."""
    br, p = sc.bridge, sc.passes[0]
    veh = p.vehicle
    t = res.t
    dt = t[1] - t[0]
    nb, nv = br.n_dof, veh.n_dof
    zr, zrate = sc.wheel_road(p, veh, t)
    xb = sc.to_bridge_x(res.wheel_x[:, 0])
    Mb, Cb, Kb = (np.asarray(a.toarray()) for a in (br.M, br.C, br.K))
    W = np.asarray(veh.W, dtype=float)[0]            # (nv,)
    kt, ct = float(veh.kt[0]), float(veh.ct[0])
    P0 = float(veh.static_wheel_loads(sc.gravity)[0])
    n = nb + nv
    M = np.zeros((n, n))
    M[:nb, :nb], M[nb:, nb:] = Mb, veh.M
    on = res.on_deck[:, 0]
    rows = np.zeros((t.size, nb))
    rows[on] = np.asarray(br.deck_interpolation(xb[on], np.zeros(int(on.sum()))).toarray())

    def system(k):
        row = rows[k]
        g = np.concatenate([row, -W])               # d = r + g . X
        C = np.zeros((n, n))
        K = np.zeros((n, n))
        C[:nb, :nb], C[nb:, nb:] = Cb, veh.C
        K[:nb, :nb], K[nb:, nb:] = Kb, veh.K
        s = np.concatenate([row, -W])               # generalised force direction: -N^T, W^T
        C += ct * np.outer(s, g)
        K += kt * np.outer(s, g)
        F = -s * (kt * zr[k, 0] + ct * zrate[k, 0])
        F[:nb] -= row * P0
        return C, K, F, g

    X = np.zeros(n)
    X[nb:] = res.vehicle_displacement[0]
    V = np.zeros(n)
    C, K, F, g = system(0)
    A = np.linalg.solve(M, F - C @ V - K @ X)
    disp = np.zeros(t.size)
    force = np.zeros(t.size)
    rows_out = np.asarray(br.deck_interpolation(res.output_x[:1], res.output_y[:1])
                          .toarray()).ravel()
    force[0] = P0 + kt * (zr[0, 0] + g @ X) + ct * (zrate[0, 0] + g @ V)
    b, gm = 0.25, 0.5
    for k in range(1, t.size):
        C, K, F, g = system(k)
        lhs = M / (b * dt**2) + gm / (b * dt) * C + K
        rhs = F + M @ (X / (b * dt**2) + V / (b * dt) + (0.5 / b - 1) * A) \
            + C @ (gm / (b * dt) * X + (gm / b - 1) * V + dt * (0.5 * gm / b - 1) * A)
        Xn = np.linalg.solve(lhs, rhs)
        An = (Xn - X) / (b * dt**2) - V / (b * dt) - (0.5 / b - 1) * A
        V = V + dt * ((1 - gm) * A + gm * An)
        X, A = Xn, An
        disp[k] = rows_out @ X[:nb]
        force[k] = P0 + kt * (zr[k, 0] + g @ X) + ct * (zrate[k, 0] + g @ V)
    return disp, force


@pytest.mark.slow   # ~900 dense steps of the monolithic reference: 10-35 s
def test_coupled_solver_matches_monolithic_newmark():
    br = slab(12.0, 2.0, 0.4, E=3.5e10, nu=0.0, density=2500.0, mesh=(12, 2), damping=0.02)
    x = np.arange(0.0, 40.0, 0.01)
    road = types.SimpleNamespace(x=x, z=0.002 * (1 - np.cos(2 * math.pi * x / 2.3)))
    veh = quarter_car(ms=2500.0, mu=300.0, ks=2.5e5, cs=8e3, kt=1.5e6, ct=2e3)
    sc = Scenario(bridge=br, vehicle=veh, speed=15.0, road=road, approach=2.0, dt=1e-3)
    res = simulate(sc, backend="coupled-fem", penalty=None)
    assert np.all(res.in_contact)                    # the reference is bilateral
    disp, force = _reference(sc, res)
    scale_d = np.max(np.abs(disp))
    np.testing.assert_allclose(res.displacement[:, 0], disp, rtol=0, atol=1e-9 * scale_d)
    np.testing.assert_allclose(res.contact_force[:, 0], force, rtol=1e-9)
