"""Euler-Bernoulli beam bridges vs closed-form beam theory."""

from __future__ import annotations

import math

import numpy as np
import pytest

import vbi_backends as vbi

EI = 3.5e10 * 1.3901
MU = 18358.0
L = 25.0


def f_ss(j: int, span: float = L) -> float:
    """Simply supported beam natural frequency, Hz."""
    return (j * math.pi / span) ** 2 * math.sqrt(EI / MU) / (2 * math.pi)


def test_simply_supported_frequencies():
    br = vbi.bridges.beam(spans=[L], EI=EI, mass_per_length=MU, n_elements=50)
    f, shapes = br.eigen(4)
    # Hermite elements converge as h^4 in frequency: with 50 elements the 4th mode
    # (12.5 elements per half wave) is within ~3e-6; 1e-5 leaves margin
    np.testing.assert_allclose(f, [f_ss(j) for j in range(1, 5)], rtol=1e-5)
    # mass-normalised
    np.testing.assert_allclose(shapes.T @ br.M @ shapes, np.eye(4), atol=1e-10)


def test_fixed_and_continuous_frequencies():
    c = math.sqrt(EI / MU) / (2 * math.pi)
    fixed = vbi.bridges.beam(spans=[L], EI=EI, mass_per_length=MU, n_elements=40,
                             supports="fixed")
    # clamped-clamped beta1 L = 4.73004; FE error O(h^4) ~ 1e-7
    assert fixed.eigen(1)[0][0] == pytest.approx(4.73004074**2 / L**2 * c, rel=1e-5)
    two = vbi.bridges.beam(spans=[L, L], EI=EI, mass_per_length=MU, n_elements=80)
    f = two.eigen(2)[0]
    # two equal continuous spans: mode 1 = simply supported span (antisymmetric),
    # mode 2 = propped-cantilever span (beta L = 3.92660)
    assert f[0] == pytest.approx(f_ss(1), rel=1e-5)
    assert f[1] == pytest.approx(3.92660231**2 / L**2 * c, rel=1e-5)
    np.testing.assert_allclose(two.midspans, [12.5, 37.5])


def test_static_deflection_and_moment_exact_at_nodes():
    br = vbi.bridges.beam(spans=[L], EI=EI, mass_per_length=MU, n_elements=20)
    P = 1e5
    u = br.static(br.point_load(L / 2, force=-P))
    w = br.deck_interpolation(np.array([L / 2])) @ u
    # Hermite elements are nodally exact for point loads at nodes: round-off only
    assert w[0] == pytest.approx(-P * L**3 / (48 * EI), rel=1e-10)
    m = br.moment_interpolation(np.array([L / 2, L / 4])) @ u
    # nodal average of the (linear) element curvatures: exact for the piecewise-linear
    # moment diagram of a point load at a node
    np.testing.assert_allclose(m, [P * L / 4, P * L / 8], rtol=1e-9)
    # off-deck points give zero rows
    assert br.deck_interpolation(np.array([-1.0, L + 1.0])).nnz == 0


def test_support_spring():
    kv = 5e7
    P = 1e5
    br = vbi.bridges.beam(spans=[L], EI=EI, mass_per_length=MU, n_elements=20,
                          supports=["pinned", kv])
    u = br.static(br.point_load(L / 2, force=-P))
    w = (br.deck_interpolation(np.array([L / 2])) @ u)[0]
    # bending + half of the spring settlement (P/2)/kv (rigid-body rotation about x=0)
    assert w == pytest.approx(-(P * L**3 / (48 * EI) + 0.5 * (P / 2) / kv), rel=1e-9)


def test_rayleigh_damping_ratios():
    br = vbi.bridges.beam(spans=[L], EI=EI, mass_per_length=MU, n_elements=30,
                          damping=(0.02, 0.03))
    f, ph = br.eigen(3)
    zeta = np.diag(ph.T @ br.C @ ph) / (2 * 2 * math.pi * f)
    np.testing.assert_allclose(zeta[:2], [0.02, 0.03], rtol=1e-8)
    # Rayleigh: zeta(w) = a0/(2w) + a1 w/2 grows above mode 2
    assert zeta[2] > 0.03
    coeff = vbi.bridges.beam(spans=[L], damping={"a0": 0.1, "a1": 0.0})
    np.testing.assert_allclose(coeff.C.toarray(), 0.1 * coeff.M.toarray())


@pytest.mark.parametrize("kwargs, match", [
    ({"spans": [-1.0]}, "spans"),
    ({"EI": 0.0}, "EI"),
    ({"mass_per_length": [1.0, 2.0]}, "mass_per_length"),
    ({"n_elements": 1}, "n_elements"),
    ({"supports": ["free", "free"]}, "mechanism"),
    ({"supports": ["pinned", "glued"]}, "supports"),
    ({"damping": -0.1}, "damping"),
])
def test_beam_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        vbi.bridges.beam(**kwargs)


def test_modal_damping_every_mode():
    br = vbi.bridges.beam(spans=[L], EI=EI, mass_per_length=MU, n_elements=10,
                          damping={"modal": 0.03})
    f, ph = br.eigen(br.n_dof)
    zeta = np.diag(ph.T @ br.C @ ph) / (2 * 2 * math.pi * f)
    # C = M Phi diag(2 z w) Phi^T M is diagonal in the modes: round-off only
    np.testing.assert_allclose(zeta, 0.03, rtol=1e-8)
    sc = vbi.Scenario(bridge=br, vehicle=vbi.vehicles.moving_force(1e5), speed=20.0)
    assert vbi.simulate(sc).metadata["bandwidth"] > 3  # dense C: full band
