"""Braking forces on the deck: Scenario.deck_loads and DeckBridge.longitudinal_interpolation.

Checked against hand statics: the sum of the tyre forces is ``-m a`` (Newton), split by
the static wheel loads; a horizontal force ``F`` at the deck surface (height ``h = t/2``
above the shell mid-surface, where the bearings act) of a simply supported girder deck
gives the vertical reactions ``-+F h / L`` and the sagging moment
``M(x) = -F h x / L + F h [x > a]`` about the mid-surface (a statically determinate
beam with an eccentric horizontal load: the moment jumps by ``F h`` under the load).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.sparse.linalg as spla

import vbi_backends as vbi
from vbi_backends.bridges.presets import girder_bridge


@pytest.fixture(scope="module")
def deck():
    return girder_bridge(mesh=(20, 8))


def braking_pass(direction: int = 1, approach: float = 10.0, length: float = 25.0):
    veh = vbi.vehicles.h20_44()
    prof = vbi.motion.SpeedProfile.ramp(20.0, 2.0, duration=6.0)     # a = -3 m/s^2
    start = 0.0 if direction > 0 else approach + length + veh.length + 5.0
    return vbi.VehiclePass(veh, 20.0, 0.6, start, direction=direction, profile=prof,
                           cg_height=1.5)


def _u_theta_sums(br, loads):
    nodes = np.arange(br.x_nodes.size * br.y_nodes.size)
    u, th = br.mesh_dof(nodes, 0), br.mesh_dof(nodes, 4)
    dense = loads.toarray()
    return dense[:, u[u >= 0]].sum(axis=1), dense[:, th[th >= 0]].sum(axis=1)


@pytest.mark.parametrize("direction", [1, -1])
def test_tyre_forces_sum_to_minus_m_a(deck, direction):
    p = braking_pass(direction)
    sc = vbi.Scenario(bridge=deck, passes=[p], approach=10.0)
    veh = p.vehicle
    # times with every wheel on the deck and away from the fixed-u support line
    t = np.array([0.75, 1.0, 1.3])
    xb = sc.to_bridge_x(p.wheel_road_x(veh, t))
    assert np.all((xb > 2.0) & (xb < deck.length - 0.5))
    loads = sc.deck_loads(t)
    assert loads.shape == (3, deck.n_dof)
    fu, fth = _u_theta_sums(deck, loads)
    expected = -direction * veh.mass * (-3.0)                 # N, in +x
    np.testing.assert_allclose(fu, expected, rtol=1e-12)
    np.testing.assert_allclose(fth, 0.5 * deck.material["thickness"] * expected, rtol=1e-12)


def test_split_follows_the_static_wheel_loads(deck):
    p = braking_pass()
    sc = vbi.Scenario(bridge=deck, passes=[p], approach=10.0)
    veh = p.vehicle
    t = np.array([1.0])
    loads = sc.deck_loads(t)
    xb = sc.to_bridge_x(p.wheel_road_x(veh, t))[0]
    yb = p.lane_offset + veh.wheel_y
    p0 = veh.static_wheel_loads()
    by_hand = sum(3.0 * veh.mass * p0[w] / p0.sum()
                  * deck.longitudinal_interpolation(xb[w:w + 1], yb[w:w + 1]).toarray()[0]
                  for w in range(veh.n_wheels))
    np.testing.assert_allclose(loads.toarray()[0], by_hand, rtol=1e-12, atol=1e-9)


def test_surface_force_static_moment_against_hand_statics(deck):
    F, a = 1.0e5, 12.5
    h, L = 0.5 * deck.material["thickness"], deck.length
    rows = deck.longitudinal_interpolation(np.array([a]), np.array([0.6]))
    q = spla.spsolve(deck.K.tocsc(), np.asarray(rows.T @ np.array([F])).ravel())
    xs = np.array([2.0, 5.0, 8.0, 11.0, 14.0, 17.0, 20.0, 23.0])
    hand = -F * h * xs / L + F * h * (xs > a)
    # statically determinate total section moment: exact up to the sparse solve
    np.testing.assert_allclose(deck.moment_interpolation(xs) @ q, hand, rtol=1e-8)
    # the girders' share of it (their strips partition the width)
    g = sum(deck.girder_moment_interpolation(8.0) @ q)
    assert float(np.sum(g)) == pytest.approx(-F * h * 8.0 / L, rel=1e-8)


def test_constant_speed_has_no_deck_loads(deck):
    sc = vbi.Scenario(bridge=deck, vehicle=vbi.vehicles.h20_44(), speed=20.0)
    assert sc.deck_loads(np.linspace(0, 1, 5)) is None


def test_beams_and_plates_warn_once_and_return_none():
    for br in (vbi.bridges.beam(spans=[25.0]),
               vbi.bridges.slab(length=20.0, width=8.0, thickness=0.6, mesh=(10, 4))):
        sc = vbi.Scenario(bridge=br, passes=[braking_pass(length=br.length)], approach=10.0)
        assert getattr(br, "longitudinal_interpolation", lambda x, y: None)(
            np.zeros(1), np.zeros(1)) is None
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            assert sc.deck_loads(np.array([1.0])) is None
            assert sc.deck_loads(np.array([2.0])) is None
        assert len(w) == 1 and "no longitudinal DOFs" in str(w[0].message)


def test_braking_run_applies_the_deck_loads_end_to_end(deck, monkeypatch):
    # coupled-fem run of the braking pass, with and without its deck loads: the difference
    # of the quasi-static midspan moment is the hand statics sum_w F_w h (-x/L + [x > a_w])
    # of the tyre forces F_w = 3 m P0_w / sum P0 (exact: a statically determinate span)
    p = braking_pass()
    sc = vbi.Scenario(bridge=deck, passes=[p], approach=10.0)
    veh, h, L = p.vehicle, 0.5 * deck.material["thickness"], deck.length
    with_loads = vbi.simulate(sc, backend="coupled-fem")
    monkeypatch.setattr(vbi.Scenario, "deck_loads", lambda self, t: None)
    without = vbi.simulate(sc, backend="coupled-fem")
    t = with_loads.t
    xb = sc.to_bridge_x(p.wheel_road_x(veh, t))
    xm = float(with_loads.moment_x[0])
    # every wheel on the deck and two elements (2.5 m at mesh 20 x 8) away from the
    # section: the FE moment smears the jump F h under a load over its neighbour elements
    on = np.all((xb > 0.5) & (xb < L - 0.5) & (np.abs(xb - xm) > 2.5), axis=1)
    assert on.sum() > 50
    p0 = veh.static_wheel_loads()
    fw = 3.0 * veh.mass * p0 / p0.sum()
    hand = (fw[None, :] * h * (-xm / L + (xm > xb))).sum(axis=1)
    diff = with_loads.static_moment[:, 0] - without.static_moment[:, 0]
    np.testing.assert_allclose(diff[on], hand[on], rtol=1e-6, atol=1e-6 * np.abs(hand).max())
    # and the dynamic moment feels it: its change follows the quasi-static one (plus the
    # deck's free vibration after each tyre force enters: correlation 0.89 measured)
    dyn = with_loads.moment[:, 0] - without.moment[:, 0]
    assert np.corrcoef(dyn[on], diff[on])[0, 1] > 0.7


@pytest.fixture(scope="module")
def deck_on_bearings():
    """The preset with the longitudinal restraint at the girder soffit (AASHTO IV yb)."""
    from vbi_backends.bridges.presets import AASHTO_TYPE_IV_YB

    return girder_bridge(mesh=(20, 8), bearing_offset=AASHTO_TYPE_IV_YB)


def test_bearing_level_restraint_against_hand_statics(deck_on_bearings):
    # a horizontal force F at the deck surface (height h above the mid-surface) and the
    # fixed bearings d below the mid-surface: lever e = h + d; moment equilibrium gives the
    # vertical reactions -+F e / L, and the sagging moment about the mid-surface is
    # M(x) = -F e x / L + F d + F h [x > a] (the horizontal reaction -F acts d below the
    # axis: the constant F d; M(L) = 0). Statically determinate: exact up to the solve.
    br = deck_on_bearings
    F, a = 1.0e5, 12.5
    h, L = 0.5 * br.material["thickness"], br.length
    d = br.bearing_depth
    assert d == pytest.approx(br.material["girder_offset"] + 24.73 * 0.0254, rel=1e-12)
    assert h + d == pytest.approx(1.59, abs=0.01)            # the AASHTO IV lever arm
    rows = br.longitudinal_interpolation(np.array([a]), np.array([0.6]))
    q = spla.spsolve(br.K.tocsc(), np.asarray(rows.T @ np.array([F])).ravel())
    xs = np.array([2.0, 5.0, 8.0, 11.0, 14.0, 17.0, 20.0, 23.0])
    hand = -F * (h + d) * xs / L + F * d + F * h * (xs > a)
    np.testing.assert_allclose(br.moment_interpolation(xs) @ q, hand, rtol=1e-8)
    g = br.girder_moment_interpolation(8.0) @ q
    assert float(np.sum(g)) == pytest.approx(-F * (h + d) * 8.0 / L + F * d, rel=1e-8)
    kb, _, _ = br.bearing_reaction_rows()
    per_support = (kb @ q).reshape(2, -1).sum(axis=1)
    np.testing.assert_allclose(per_support, [-F * (h + d) / L, F * (h + d) / L], rtol=1e-8)
    # against the restraint at the mid-surface: the end reactions are (h + d) / h = 14.5
    # times larger, the effect the mid-surface model understates
    assert abs(per_support[1]) / (F * h / L) > 10


def test_bearing_offset_changes_nothing_vertical_statically(deck, deck_on_bearings):
    # one longitudinal restraint: the span stays statically determinate, so a vertical
    # load gives the same section moments (the restraint carries no force)
    # (100 kN down at x = 10 m; sections more than two elements from it: hand statics
    # P (L - a) x / L left of the load, P a (L - x) / L right of it, exact there)
    x = np.array([3.0, 15.0, 20.0])
    hand = np.array([1e5 * 15.0 * 3.0 / 25.0, 1e5 * 10.0 * 10.0 / 25.0, 1e5 * 10.0 * 5.0 / 25.0])
    for br in (deck, deck_on_bearings):
        f = br.point_load(10.0, -1.2, -1e5)
        m = br.moment_interpolation(x) @ spla.spsolve(br.K.tocsc(), f)
        np.testing.assert_allclose(m, hand, rtol=1e-8)


def test_braking_run_on_bearings_against_hand_statics(deck_on_bearings, monkeypatch):
    # the end-to-end check of test_braking_run_applies_the_deck_loads_end_to_end with the
    # restraint at the soffit: the braking share of the quasi-static midspan moment is
    # sum_w F_w (-(h + d) x / L + d + h [x > a_w])
    br = deck_on_bearings
    p = braking_pass()
    sc = vbi.Scenario(bridge=br, passes=[p], approach=10.0)
    veh, h, L, d = p.vehicle, 0.5 * br.material["thickness"], br.length, br.bearing_depth
    with_loads = vbi.simulate(sc, backend="coupled-fem")
    monkeypatch.setattr(vbi.Scenario, "deck_loads", lambda self, t: None)
    without = vbi.simulate(sc, backend="coupled-fem")
    xb = sc.to_bridge_x(p.wheel_road_x(veh, with_loads.t))
    xm = float(with_loads.moment_x[0])
    on = np.all((xb > 0.5) & (xb < L - 0.5) & (np.abs(xb - xm) > 2.5), axis=1)
    assert on.sum() > 50
    p0 = veh.static_wheel_loads()
    fw = 3.0 * veh.mass * p0 / p0.sum()
    hand = (fw[None, :] * (-(h + d) * xm / L + d + h * (xm > xb))).sum(axis=1)
    diff = with_loads.static_moment[:, 0] - without.static_moment[:, 0]
    np.testing.assert_allclose(diff[on], hand[on], rtol=1e-6, atol=1e-6 * np.abs(hand).max())
