"""Road features at the bridge: expansion-joint steps and gaps, approach-slab settlement.

References are computed here, outside the code under test: the closed-form feature
shapes, dense trapezoidal quadrature of the patch average, and an own solve_ivp of
the quarter car over a settlement dip on the rigid approach.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import roadsurf as rs
import vbi_backends as vbi
from vbi_backends import builders
from vbi_backends.contact import road_elevation
from vbi_backends.scenario_io import scenario_from_dict


def beam10():
    return vbi.bridges.beam(spans=(10.0,), n_elements=10)


# ---- shapes ------------------------------------------------------------------------
def test_patch_averaged_sharp_step_is_a_ramp_of_the_patch_length():
    step = vbi.JointStep(x=3.0, height=-0.015)
    L = 0.3
    x = np.linspace(2.5, 3.5, 201)
    z, dz = road_elevation(None, [step], x, np.zeros_like(x), L)
    ramp = -0.015 * np.clip((x - 3.0) / L + 0.5, 0.0, 1.0)
    slope = np.where(np.abs(x - 3.0) < L / 2, -0.015 / L, 0.0)
    np.testing.assert_allclose(z, ramp, rtol=0, atol=1e-15)  # exact (closed-form integral)
    inner = np.abs(np.abs(x - 3.0) - L / 2) > 1e-9  # the slope jumps at the ramp ends
    np.testing.assert_allclose(dz[inner], slope[inner], rtol=0, atol=1e-13)


def test_patch_average_of_ramped_step_and_gap_vs_quadrature():
    feats = [vbi.JointStep(x=2.0, height=0.02, length=0.1),
             vbi.JointGap(x=2.0, width=0.08, depth=0.03)]
    L = 0.25
    for f in feats:
        for x0 in (1.8, 1.9, 1.97, 2.0, 2.06, 2.2):
            xs = np.linspace(x0 - L / 2, x0 + L / 2, 200001)
            ref = np.trapezoid(f.elevation(xs)[0], xs) / L
            z, _ = road_elevation(None, [f], np.array([x0]), np.zeros(1), L)
            # trapezoid (h = L / 2e5) across a jump: error <= depth h / (2 L) = 7.5e-8 m per
            # jump in the average, two jumps at most
            assert z[0] == pytest.approx(ref, abs=1.6e-7), (f, x0)


def test_gap_narrower_than_the_patch_is_bridged():
    gap = vbi.JointGap(x=0.0, width=0.05, depth=0.04)
    z, _ = road_elevation(None, [gap], np.array([0.0]), np.zeros(1), 0.25)
    assert z[0] == pytest.approx(-0.04 * 0.05 / 0.25, rel=1e-12)


def test_settlement_dip_elevation_and_slope_vs_formula():
    d, Lc, xj = 0.025, 8.0, 40.0
    for side, u0 in (("before", xj - Lc), ("after", xj)):
        dip = vbi.SettlementDip(x=xj, depth=d, length=Lc, side=side)
        x = np.linspace(u0 - 2, u0 + Lc + 2, 401)
        u = x - u0
        inside = (u > 0) & (u < Lc)
        zf = np.where(inside, -d * (1 - np.cos(2 * np.pi * u / Lc)) / 2, 0.0)
        sf = np.where(inside, -d * np.pi / Lc * np.sin(2 * np.pi * u / Lc), 0.0)
        z, dz = road_elevation(None, [dip], x, np.zeros_like(x))
        np.testing.assert_allclose(z, zf, rtol=0, atol=1e-15)
        np.testing.assert_allclose(dz, sf, rtol=0, atol=1e-15)
        assert dip.elevation(np.array([u0 + Lc / 2]))[0][0] == pytest.approx(-d)


# ---- a vehicle over the features ---------------------------------------------------
def test_quarter_car_over_a_long_shallow_dip_vs_solve_ivp():
    qc = vbi.vehicles.quarter_car(ct=200.0)
    v, d, Lc = 15.0, 0.02, 20.0
    dip = vbi.SettlementDip(x=30.0, depth=d, length=Lc)  # on [10, 30] m, the rigid approach
    sc = vbi.Scenario(bridge=beam10(), vehicle=qc, speed=v, bumps=[dip], approach=40.0,
                      dt=2e-4, retained_modes=1)
    res = vbi.simulate(sc, "planar")
    ms, mu = qc.M[0, 0], qc.M[1, 1]
    ks, cs = qc.K[0, 0], qc.C[0, 0]
    kt, ct = float(qc.kt[0]), float(qc.ct[0])

    def rhs(t, s):
        zs, zu, vs, vu = s
        r, rs_ = dip.elevation(np.array([v * t]))
        fs = ks * (zs - zu) + cs * (vs - vu)
        ft = kt * (zu - r[0]) + ct * (vu - v * rs_[0])
        return [vs, vu, -fs / ms, (fs - ft) / mu]

    t_end = 38.0 / v
    sel = res.t <= t_end
    ref = solve_ivp(rhs, (0, t_end), [0, 0, 0, 0], t_eval=res.t[sel], rtol=1e-10,
                    atol=1e-12, max_step=0.01)
    i_s = res.vehicle_dofs.index("0:body.bounce")
    i_u = res.vehicle_dofs.index("0:axle.bounce")
    assert res.in_contact[sel].all()
    # Newmark relative phase error (omega dt)^2 / 12: 1.6e-5 at the 11 Hz wheel hop,
    # 3e-7 at the 1.5 Hz body mode, on responses no larger than the depth: 2e-5 d
    # (measured 1e-7 d)
    np.testing.assert_allclose(res.vehicle_displacement[sel, i_s], ref.y[0], rtol=0,
                               atol=2e-5 * d)
    np.testing.assert_allclose(res.vehicle_displacement[sel, i_u], ref.y[1], rtol=0,
                               atol=2e-5 * d)
    assert np.min(ref.y[0]) < -0.8 * d  # the test is not trivially satisfied


def test_patch_on_sharp_step_equals_point_contact_on_a_ramp_of_the_patch_length():
    L = 0.25
    kw = dict(bridge=beam10(), vehicle=vbi.vehicles.h20_44(), speed=20.0, approach=12.0,
              retained_modes=3)
    sharp = vbi.Scenario(bumps=[vbi.JointStep(x=12.0, height=0.01)], tyre_patch=(L, 0.0),
                         **kw)
    ramp = vbi.Scenario(bumps=[vbi.JointStep(x=12.0, height=0.01, length=L)],
                        dt=sharp.time_step()[0], **kw)
    a = vbi.simulate(sharp, "planar")
    b = vbi.simulate(ramp, "planar")
    np.testing.assert_allclose(a.contact_force, b.contact_force, rtol=1e-10, atol=1e-6)
    acc = np.abs(a.vehicle_acceleration).max()
    assert np.isfinite(acc) and acc > 0
    # the default step resolves the patch-averaged step (ramp + patch = L here)
    assert sharp.excitation_time_step() == pytest.approx(L / 20.0 / 20.0)


def test_point_contact_on_a_sharp_feature_is_refused():
    kw = dict(bridge=beam10(), vehicle=vbi.vehicles.quarter_car(), speed=10.0,
              approach=5.0)
    for f in (vbi.JointStep(x=5.0, height=0.01), vbi.JointGap(x=5.0, width=0.05, depth=0.02)):
        with pytest.raises(ValueError, match="point tyre contact"):
            vbi.Scenario(bumps=[f], **kw)
        with pytest.raises(ValueError, match="point tyre contact"):
            road_elevation(None, [f], np.array([5.0]), np.zeros(1))
        vbi.Scenario(bumps=[f], tyre_patch="vehicle", **kw)  # the quarter car's 0.25 m patch


# ---- bad input, files -----------------------------------------------------------------
@pytest.mark.parametrize("factory, key", [
    (lambda: vbi.JointStep(x=1.0, height=0.01, length=-0.1), "JointStep length"),
    (lambda: vbi.JointStep(x=1.0, height=0.0), "JointStep height"),
    (lambda: vbi.JointGap(x=1.0, width=-0.05, depth=0.02), "JointGap width"),
    (lambda: vbi.JointGap(x=1.0, width=0.05, depth=-0.02), "JointGap depth"),
    (lambda: vbi.SettlementDip(x=1.0, depth=0.02, length=-3.0), "SettlementDip length"),
    (lambda: vbi.SettlementDip(x=1.0, depth=-0.02, length=3.0), "SettlementDip depth"),
    (lambda: vbi.SettlementDip(x=1.0, depth=0.02, length=3.0, side="up"), "side"),
    (lambda: vbi.JointStep(x=math.nan, height=0.01), "JointStep x"),
])
def test_bad_feature_input_names_the_key(factory, key):
    with pytest.raises(ValueError, match=key):
        factory()


def test_scenario_file_accepts_features_where_bumps_are_accepted():
    data = {"bridge": {"type": "beam", "spans": [10.0], "n_elements": 10},
            "vehicle": {"type": "quarter_car", "speed": 10.0},
            "bumps": [{"x": 2.0, "height": 0.01, "length": 0.5},
                      {"type": "joint_step", "x": 5.0, "height": 0.01, "length": 0.2},
                      {"type": "joint_gap", "x": 15.0, "width": 0.05, "depth": 0.02},
                      {"type": "settlement_dip", "x": 5.0, "depth": 0.02, "length": 4.0}],
            "settings": {"approach": 5.0, "tyre_patch": "vehicle"}}
    sc = scenario_from_dict(data)[0]
    assert [type(b).__name__ for b in sc.bumps] == ["Bump", "JointStep", "JointGap",
                                                    "SettlementDip"]
    with pytest.raises(ValueError, match=r"joint_step.*JointStep length"):
        builders.build_bump({"type": "joint_step", "x": 5.0, "height": 0.01, "length": -1.0})
    with pytest.raises(ValueError, match="type must be one of"):
        builders.build_bump({"type": "pothole", "x": 5.0})
    with pytest.raises(ValueError, match="unknown key 'height'"):
        builders.build_bump({"type": "joint_gap", "x": 5.0, "height": 0.01})


def test_study_files_accept_road_features_and_run_them():
    from vbi_backends.study import Study, StudyError, simulate_task
    from vbi_backends.study.simulation import check_models

    d = {"study": {"name": "joints", "seed": 5, "samples": 1},
         "grid": {"speeds": [20.0], "descriptions": ["identical"], "backends": ["planar"]},
         "road": {"class": "A", "dx": 0.1, "approach": 10.0},
         "bridge": {"type": "beam", "spans": [20.0], "n_elements": 10, "damping": 0.02},
         "vehicle": {"type": "h20_44"},
         "bumps": [{"type": "joint_step", "x": 10.0, "height": 0.01, "length": 0.1},
                   {"type": "settlement_dip", "x": 10.0, "depth": 0.02, "length": 5.0}]}
    st = Study.from_dict(d)
    check_models(st)
    with_joints = simulate_task(st, st.tasks()[0])
    smooth = simulate_task(Study.from_dict({**d, "bumps": []}), st.tasks()[0])
    with_joints, smooth = (r[0] if isinstance(r, tuple) else r for r in (with_joints, smooth))
    key = sorted(with_joints)[0]
    assert with_joints[key] != smooth[key]  # the features reach the study's runs
    sharp = {**d, "bumps": [{"type": "joint_gap", "x": 10.0, "width": 0.05, "depth": 0.02}]}
    with pytest.raises(StudyError, match="point tyre contact"):
        check_models(Study.from_dict(sharp))


def test_vanishing_patch_slope_tends_to_the_point_slope():
    # one rule for lines: a patch reads the moving average of the point reading (the
    # interpolated samples and their np.gradient slopes g), so as L -> 0 its slope tends
    # to the point slope. Closed form of the limit: g is piecewise linear, so a window
    # inside one segment reads g(x) exactly, and a window centred on a sample x_i reads
    # g_i + L (k_r - k_l) / 8 (k_l, k_r: the slopes of g on either side): first order in
    # L. Tolerance: the round-off of a difference of antiderivatives over L,
    # 64 eps max|G| / L with |G| <= x_max max|g|.
    p = rs.profile(rs.ISO8608("C"), length=60.0, dx=0.05, seed=7)
    g = np.gradient(p.z, p.x)
    assert 0.005 < np.std(g) < 0.05          # the review's case: rms slope ~ 0.017
    i = np.arange(100, 1100, 7)             # samples well inside the road
    k = np.diff(g) / np.diff(p.x)
    for L in (1e-2, 1e-3, 1e-4):
        tol = 64 * np.finfo(float).eps * p.x[-1] * np.abs(g).max() / L
        # inside one segment (centre at a quarter of it, L < dx / 2)
        xin = p.x[i] + 0.25 * 0.05
        _, s = road_elevation(p, (), xin, np.zeros(xin.size), L)
        np.testing.assert_allclose(s, np.interp(xin, p.x, g), rtol=0, atol=tol)
        # centred on samples
        _, s = road_elevation(p, (), p.x[i], np.zeros(i.size), L)
        np.testing.assert_allclose(s - g[i], L * (k[i] - k[i - 1]) / 8, rtol=0, atol=tol)
    # point contact reads g itself
    _, s0 = road_elevation(p, (), p.x[i], np.zeros(i.size))
    np.testing.assert_allclose(s0, g[i], rtol=0, atol=1e-15)
    # the review's measurement: at a 1e-4 m patch the slope differed from the point slope
    # by 1.4e-2 (rms slope 0.017); now by <= 1e-4 * max|dg/dx| / 8
    _, s = road_elevation(p, (), p.x[i], np.zeros(i.size), 1e-4)
    assert np.abs(s - g[i]).max() <= 1e-4 * np.abs(k).max() / 8 + 1e-9


def test_rectangular_bump_follows_the_jump_rule():
    # a rectangular bump has two elevation jumps: refused at point contact as a sharp
    # JointStep / JointGap; a cosine bump (slope-continuous) is accepted; a patch reads
    # the rectangle's exact average
    kw = dict(bridge=beam10(), vehicle=vbi.vehicles.quarter_car(), speed=10.0,
              approach=5.0)
    plank = vbi.Bump(x=5.0, height=0.02, length=0.5, shape="rectangular")
    assert plank.sharp and not vbi.Bump(x=5.0, height=0.02, length=0.5).sharp
    with pytest.raises(ValueError, match="point tyre contact"):
        vbi.Scenario(bumps=[plank], **kw)
    with pytest.raises(ValueError, match="point tyre contact"):
        road_elevation(None, [plank], np.array([5.0]), np.zeros(1))
    vbi.Scenario(bumps=[vbi.Bump(x=5.0, height=0.02, length=0.5)], **kw)
    vbi.Scenario(bumps=[plank], tyre_patch="vehicle", **kw)
    z, _ = road_elevation(None, [plank], np.array([5.0, 5.3]), np.zeros(2), 0.2)
    # centre: the patch inside the plank (h); 5.3: 0.05 of the 0.2 m patch on it
    np.testing.assert_allclose(z, [0.02, 0.02 * 0.05 / 0.2], rtol=1e-12)
