"""Damage cases (vbi_backends.damage): exact frequency scaling, first-order perturbation,
new-bridge caches, refusals."""

from __future__ import annotations

import numpy as np
import pytest

import vbi_backends as vbi
from vbi_backends import damage
from vbi_backends.backends import factors
from vbi_backends.bridges import base as bridge_base
from vbi_backends.bridges.presets import AASHTO_TYPE_IV


@pytest.fixture(scope="module")
def deck():
    """A coarse 4-girder deck (small enough for fast eigen-solutions)."""
    return vbi.bridges.girder_deck(spans=[25.0], width=9.6, n_girders=4, girder=AASHTO_TYPE_IV,
                                   deck_thickness=0.22, girder_offset=0.85, mesh=(20, 8),
                                   damping=0.02)


def _shift(br, dam, ke, alpha, k):
    """Exact and first-order eigenvalue shifts (rad^2/s^2) of the k lowest modes."""
    f0, phi = br.eigen(k)
    f1, _ = dam.eigen(k)
    exact = (2 * np.pi * f1) ** 2 - (2 * np.pi * f0) ** 2
    # Rayleigh quotient perturbation with mass-normalised modes: -alpha phi^T K_e phi
    first = -alpha * np.einsum("ij,ij->j", phi, ke @ phi)
    return exact, first


@pytest.mark.parametrize("alpha", [0.02, 0.1, 0.3])
def test_uniform_modulus_loss_scales_frequencies_by_sqrt(deck, alpha):
    # K_d = (1 - alpha) K with M unchanged: f_d / f = sqrt(1 - alpha) exactly; the
    # tolerance is the eigen-solver's round-off (~1e-13 here), well inside 1e-10
    f0, _ = deck.eigen(6)
    f1, _ = damage.modulus(deck, alpha).eigen(6)
    np.testing.assert_allclose(f1 / f0, np.sqrt(1 - alpha), rtol=1e-10, atol=0)
    slab = vbi.bridges.slab(length=20.0, width=8.0, thickness=0.6, mesh=(16, 6))
    g0, _ = slab.eigen(4)
    g1, _ = damage.modulus(slab, alpha).eigen(4)
    np.testing.assert_allclose(g1 / g0, np.sqrt(1 - alpha), rtol=1e-10, atol=0)


def test_uniform_modulus_loss_beam():
    # dense eigh on a beam: backward error eps * lambda_max / lambda_1 ~ 2e-16 * 1e5 per
    # mode for 20 elements, so the ratio holds to 1e-9 (not 1e-10) there
    br = vbi.bridges.beam(n_elements=20)
    d = damage.modulus(br, 0.1)
    np.testing.assert_allclose(d.eigen(3)[0] / br.eigen(3)[0], np.sqrt(0.9), rtol=1e-9)
    np.testing.assert_allclose(d.EI_elements, 0.9 * br.EI_elements, rtol=1e-15)


@pytest.mark.parametrize("alpha", [0.05, 0.1])
def test_whole_girder_loss_matches_first_order_perturbation(deck, alpha):
    # the mode shape barely changes when a whole girder softens: the first-order shift is
    # within 5 % (measured 3.6 % at alpha = 0.1, mode 1)
    ke = damage.element_stiffness(deck, part="girders", girder_index=1)
    exact, first = _shift(deck, damage.girder(deck, alpha, 1), ke, alpha, 4)
    np.testing.assert_allclose(exact, first, rtol=0.05)


@pytest.mark.parametrize("bearing_offset", [None, 0.5])
def test_element_stiffness_is_the_decks_own_with_tied_bearings(bearing_offset):
    # K = tie^T (sum of element matrices + bearing springs) tie: K - K_e(all) is the
    # bearings' part, positive semi-definite. With bearing_offset the bearings' u is tied
    # to theta_y; element terms on tied DOFs dropped instead of moved made K - K_e
    # indefinite (min eigenvalue -0.36 max|K|) and a 10 % deck loss had a negative
    # eigenvalue. Round-off bound: n eps max|K| (n = 594 DOFs)
    br = vbi.bridges.girder_bridge(mesh=(10, 8), bearing_offset=bearing_offset)
    assert (br.tie is not None) == (bearing_offset is not None)
    k = br.K.toarray()
    ke = damage.element_stiffness(br, part="all").toarray()
    scale = np.abs(k).max()
    assert np.linalg.eigvalsh(k - ke).min() >= -k.shape[0] * np.finfo(float).eps * scale
    # a whole-girder loss: the first-order shift within 5 %, as on the untied deck
    ke1 = damage.element_stiffness(br, part="girders", girder_index=1)
    exact, first = _shift(br, damage.girder(br, 0.05, 1), ke1, 0.05, 4)
    np.testing.assert_allclose(exact, first, rtol=0.05)


def test_local_loss_perturbation_error_is_second_order(deck):
    # a girder segment or a beam segment: the curvature concentrates in the soft region,
    # so first-order error / shift grows linearly with alpha (second-order error);
    # within 5 % up to alpha = 0.02 (girder segment) and 0.05 (beam), and the relative
    # error doubles from alpha = 0.01 to 0.02 (slope 1 within 10 %)
    kw = dict(part="girders", girder_index=0, x=(5.0, 12.0))
    ke = damage.element_stiffness(deck, **kw)
    rel = []
    for a in (0.01, 0.02):
        exact, first = _shift(deck, damage.element_region(deck, a, **kw), ke, a, 4)
        rel.append(np.abs(exact / first - 1))
        assert np.all(rel[-1] < 0.05)
    np.testing.assert_allclose(rel[1] / rel[0], 2.0, rtol=0.1)
    br = vbi.bridges.beam(n_elements=20)
    keb = damage.element_stiffness(br, x=(10.0, 13.0))
    exact, first = _shift(br, damage.girder_segment(br, 0.05, 0, x=(10.0, 13.0)), keb, 0.05, 3)
    np.testing.assert_allclose(exact, first, rtol=0.05)


def test_slab_patch_lowers_frequencies(deck):
    d = damage.slab_patch(deck, 0.3, x=(10.0, 15.0), y=(-2.0, 2.0))
    ke = damage.element_stiffness(deck, x=(10.0, 15.0), y=(-2.0, 2.0), part="deck")
    exact, first = _shift(deck, damage.slab_patch(deck, 0.02, x=(10.0, 15.0), y=(-2.0, 2.0)),
                          ke, 0.02, 3)
    np.testing.assert_allclose(exact, first, rtol=0.05)
    assert np.all(d.eigen(3)[0] < deck.eigen(3)[0])
    # M unchanged, Rayleigh coefficients kept
    assert (d.M != deck.M).nnz == 0
    a0, a1 = deck.rayleigh
    assert abs(d.C - (a0 * d.M + a1 * d.K)).max() <= 1e-12 * abs(d.C).max()


def test_damaged_bridge_has_its_own_caches(deck):
    d = damage.girder_segment(deck, 0.2, 1, x=(10.0, 15.0))
    assert damage.fingerprint(d) != damage.fingerprint(deck)
    assert d is not deck and "_modal_cache" not in d.__dict__
    f0, _ = deck.eigen(3)
    keys = set(bridge_base._EIGEN_CACHE)
    f1, _ = d.eigen(3)
    assert set(bridge_base._EIGEN_CACHE) - keys            # a new eigen entry
    assert np.all(f1 < f0)
    b0 = factors.band_cholesky(deck.K)
    n_before = len(factors._CACHE)
    b1 = factors.band_cholesky(d.K)
    assert len(factors._CACHE) == n_before + 1              # not the healthy factor
    assert not np.array_equal(b0[1], b1[1])
    assert d.damage_cases[-1]["case"] == "element_region"
    dd = damage.modulus(d, 0.1)
    assert len(dd.damage_cases) == 2


def test_bearing_loss_beam_and_deck():
    # beam on a support spring kv: a loss alpha leaves (1 - alpha) kv on the diagonal
    kv = 1e8
    br = vbi.bridges.beam(n_elements=20, supports=[kv, "pinned"])
    d = damage.bearing(br, 0.5, 0)
    dof = br.dof_map[0, 0]
    assert d.K[dof, dof] == pytest.approx(br.K[dof, dof] - 0.5 * kv, rel=1e-12)
    assert d.eigen(1)[0][0] < br.eigen(1)[0][0]
    g = vbi.bridges.girder_deck(spans=[25.0], width=9.6, n_girders=4, girder=AASHTO_TYPE_IV,
                                deck_thickness=0.22, girder_offset=0.85, mesh=(10, 8),
                                bearing_stiffness=1e9)
    dg = damage.bearing(g, 0.25, 2)
    assert dg.bearing_stiffness_rows[2].data[0] == pytest.approx(-0.75e9)
    assert dg.bearing_stiffness_rows[1].data[0] == pytest.approx(-1e9)


def test_refusals(deck):
    with pytest.raises(ValueError, match="rigid"):
        damage.bearing(deck, 0.1, 0)
    with pytest.raises(ValueError, match="alpha"):
        damage.modulus(deck, 1.0)
    with pytest.raises(ValueError, match="selects no element"):
        damage.element_region(deck, 0.1, x=(30.0, 40.0))
    with pytest.raises(ValueError, match="girder index"):
        damage.girder(deck, 0.1, 7)
    br = vbi.bridges.beam(n_elements=10)
    m = vbi.bridges.from_matrices(br.M, br.K, coordinates=br.x_nodes,
                                  deck_dofs=br.dof_map[:, 0])
    with pytest.raises(ValueError, match="no element data"):
        damage.element_region(m, 0.1, x=(0.0, 5.0))
    f0, _ = m.eigen(2)
    np.testing.assert_allclose(damage.modulus(m, 0.19).eigen(2)[0] / f0, 0.9, rtol=1e-9)
    with pytest.raises(ValueError, match="damage case must be one of"):
        damage.apply(deck, {"case": "rust"})


def test_apply_from_data(deck):
    a = damage.apply(deck, {"case": "girder_segment", "alpha": 0.1, "index": 1,
                            "x": [10.0, 15.0]})
    b = damage.girder_segment(deck, 0.1, 1, x=(10.0, 15.0))
    assert damage.fingerprint(a) == damage.fingerprint(b)
    assert damage.apply(deck, {"case": "healthy"}) is deck


def test_settlement_shape_is_a_rigid_rotation(deck):
    # all bearings of the first support settle by delta: a simply supported deck rotates
    # rigidly about the far support, w = -delta (1 - x / L), with no strain (round-off)
    delta, L = 0.01, deck.length
    first = np.flatnonzero(np.isclose(deck.bearing_xy[:, 0], 0.0))
    rng = np.random.default_rng(20261222)
    x = rng.uniform(0, L, 50)
    y = rng.uniform(deck.y_min, deck.y_max, 50)
    w = damage.settlement_shape(deck, first, delta, x, y)
    np.testing.assert_allclose(w, -delta * (1 - x / L), rtol=0, atol=1e-9 * delta)
    # one bearing only: the deck twists, the settled corner goes down by delta
    w1 = damage.settlement_shape(deck, [0], delta, deck.bearing_xy[:1, 0], deck.bearing_xy[:1, 1])
    np.testing.assert_allclose(w1, -delta, rtol=1e-9)
    with pytest.raises(ValueError, match="bearings must be"):
        damage.settlement_shape(deck, [99], delta, x, y)
    # elastic bearings, every one settled: a rigid translation (springs not stretched)
    g = vbi.bridges.girder_deck(spans=[25.0], width=9.6, n_girders=4, girder=AASHTO_TYPE_IV,
                                deck_thickness=0.22, girder_offset=0.85, mesh=(10, 8),
                                bearing_stiffness=1e9)
    we = damage.settlement_shape(g, np.arange(g.bearing_nodes.size), delta, x, y)
    np.testing.assert_allclose(we, -delta, rtol=1e-8)


@pytest.mark.parametrize("make", [
    lambda d: damage.girder_segment(d, 0.5, 1, x=(10.0, 15.0)),
    lambda d: damage.girder(d, 0.5, 1),
    lambda d: damage.modulus(d, 0.3),
])
def test_damaged_deck_moments_obey_statics(deck, make):
    # a static point load P at (12.5 m, y) on the simply supported 25 m deck: statics give
    # the section moment P x / 2 (x <= 12.5 m) whatever the stiffness distribution; the
    # recovered moments meet it to round-off (measured 1e-12) only when the damaged
    # elements' own terms use the damaged material (the healthy rows miss by > 5 %)
    import scipy.sparse.linalg as spla

    dam = make(deck)
    p, xs = 1.0e5, np.array([6.875, 11.875, 12.5])
    for y in (deck.girder_y[1], 0.0):
        f = -p * np.asarray(deck.deck_interpolation(np.array([12.5]), np.array([y])).toarray())
        u = spla.spsolve(dam.K.tocsc(), f.ravel())
        np.testing.assert_allclose(dam.moment_interpolation(xs) @ u, p * xs / 2, rtol=1e-9)
        g = np.concatenate([dam.girder_moment_interpolation(x) @ u for x in xs])
        np.testing.assert_allclose(g.reshape(3, -1).sum(axis=1), p * xs / 2, rtol=1e-9)
        if "modulus" not in dam.name:
            old = deck.moment_interpolation(xs) @ u
            assert np.max(np.abs(old / (p * xs / 2) - 1)) > 0.05
