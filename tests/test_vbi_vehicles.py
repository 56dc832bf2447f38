"""Vehicle builder and library: H20-44 against an independent assembly of Table 1."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg as sla

from vbi_backends import vehicles

# Table 1 of the seed (clean reading), per wheel / per side
KT_R, KT_F = 1.57e6, 7.85e5
KS_R, KS_F = 3.73e5, 1.16e5
CT_R, CT_F = 200.0, 100.0
CS_R, CS_F = 3.5e4, 2.5e4
M_RA, M_FA, M_B = 1000.0, 600.0, 17000.0
I_RA, I_FA, I_BR, I_BP = 600.0, 550.0, 1.3e4, 9.0e4
S = 4.27      # axle spacing
HALF = 0.915  # half wheel track


def h20_matrices_by_hand():
    """7-DOF H20-44 written out from the classical equations of motion.

    DOFs: body bounce z, body pitch th (nose up), body roll ph (left up), front axle
    bounce zf, front axle roll phf, rear axle bounce zr, rear axle roll phr. The body CoM is
    a = S * (M_B - 0.2*(M_B + M_FA + M_RA) + M_FA) / M_B behind the front axle.
    """
    a = S * (M_B - (0.2 * (M_B + M_FA + M_RA) - M_FA)) / M_B
    b = S - a
    M = np.diag([M_B, I_BP, I_BR, M_FA, I_FA, M_RA, I_RA])
    K = np.zeros((7, 7))
    # body-axle suspension: two springs per axle at y = +-HALF, lever +a (front), -b (rear)
    for ks, lever, iz, iph in ((KS_F, a, 3, 4), (KS_R, -b, 5, 6)):
        K[0, 0] += 2 * ks
        K[0, 1] += 2 * ks * lever
        K[1, 1] += 2 * ks * lever**2
        K[2, 2] += 2 * ks * HALF**2
        K[0, iz] -= 2 * ks
        K[1, iz] -= 2 * ks * lever
        K[2, iph] -= 2 * ks * HALF**2
        K[iz, iz] += 2 * ks
        K[iph, iph] += 2 * ks * HALF**2
    K[3, 3] += 2 * KT_F
    K[4, 4] += 2 * KT_F * HALF**2
    K[5, 5] += 2 * KT_R
    K[6, 6] += 2 * KT_R * HALF**2
    K = np.triu(K) + np.triu(K, 1).T
    return M, K, a


def test_h20_44_eigenfrequencies_vs_independent_assembly():
    veh = vehicles.h20_44()
    assert veh.n_dof == 7 and veh.n_wheels == 4
    M, K, a = h20_matrices_by_hand()
    f_ref = np.sqrt(sla.eigh(K, M, eigvals_only=True)) / (2 * math.pi)
    # same linear algebra on the same numbers: round-off only
    np.testing.assert_allclose(veh.eigenfrequencies(), f_ref, rtol=1e-10)
    body = next(b for b in veh.spec.bodies if b.name == "body")
    assert -body.x == pytest.approx(a, rel=1e-12)
    assert a == pytest.approx(3.48633, abs=1e-5)


def test_h20_44_static_split_and_damping():
    veh = vehicles.h20_44()
    g = 9.81
    p0 = veh.static_wheel_loads(g)
    W = (M_B + M_FA + M_RA) * g
    # the body CoM position is chosen for a 20/80 split: exact to round-off
    assert p0[:2].sum() == pytest.approx(0.2 * W, rel=1e-12)
    assert p0[2:].sum() == pytest.approx(0.8 * W, rel=1e-12)
    assert p0[0] == pytest.approx(p0[1], rel=1e-12)
    np.testing.assert_allclose(veh.ct, [CT_F, CT_F, CT_R, CT_R])
    # damping matrix trace: every dashpot contributes c * |d|^2
    _, _, a = h20_matrices_by_hand()
    b = S - a
    tr = 2 * CS_F * (2 + a**2 + 2 * HALF**2) + 2 * CS_R * (2 + b**2 + 2 * HALF**2)
    assert np.trace(veh.C) == pytest.approx(tr, rel=1e-12)


def test_planar_reduction_keeps_pitch_plane_modes():
    veh = vehicles.h20_44()
    pl = veh.planar()
    assert pl.dof_names == ("body.bounce", "body.pitch", "front_axle.bounce",
                            "rear_axle.bounce")
    f3 = veh.eigenfrequencies()
    # a laterally symmetric vehicle: the 4 symmetric modes are exactly the planar ones
    for f in pl.eigenfrequencies():
        assert np.min(np.abs(f3 - f)) < 1e-9 * f
    np.testing.assert_allclose(pl.static_wheel_loads(), [veh.static_wheel_loads()[:2].sum(),
                                                         veh.static_wheel_loads()[2:].sum()])
    assert pl.wheel_road_y == ((0.915, -0.915), (0.915, -0.915))
    hc = vehicles.half_car()
    np.testing.assert_allclose(hc.K, pl.K, rtol=1e-12)
    np.testing.assert_allclose(hc.M, pl.M)
    np.testing.assert_allclose(hc.kt, pl.kt)


def test_vertical_reduction_split_masses():
    veh = vehicles.h20_44()
    ve = veh.vertical()
    assert all(n.endswith(".bounce") for n in ve.dof_names)
    assert ve.n_dof == 4
    assert ve.mass == pytest.approx(veh.mass, rel=1e-12)
    np.testing.assert_allclose(ve.static_wheel_loads(), veh.planar().static_wheel_loads(),
                               rtol=1e-10)
    # each split mass sits on its own summed suspension above its axle: quarter cars
    qc_front = vehicles.quarter_car(ms=0.2 * veh.mass - M_FA, mu=M_FA, ks=2 * KS_F,
                                    cs=2 * CS_F, kt=2 * KT_F)
    f_front = qc_front.eigenfrequencies()
    for f in f_front:
        assert np.min(np.abs(ve.eigenfrequencies() - f)) < 1e-8 * f


def test_quarter_car_and_sprung_mass_closed_form():
    sm = vehicles.sprung_mass(m=5750.0, k=1.595e6)
    assert sm.eigenfrequencies()[0] == pytest.approx(math.sqrt(1.595e6 / 5750) / (2 * math.pi))
    assert sm.planar().n_dof == 1 and sm.vertical().n_dof == 1
    ms, mu, ks, kt = 250.0, 37.5, 15825.0, 163250.0
    qc = vehicles.quarter_car(ms=ms, mu=mu, ks=ks, cs=0.0, kt=kt)
    # 2-DOF characteristic equation: ms mu w^4 - (ks mu + (ks + kt) ms) w^2 + ks kt = 0
    aa, bb, cc = ms * mu, -(ks * mu + (ks + kt) * ms), ks * kt
    w2 = np.sort(np.roots([aa, bb, cc]).real)
    np.testing.assert_allclose(qc.eigenfrequencies(), np.sqrt(w2) / (2 * math.pi), rtol=1e-10)
    mf = vehicles.moving_force([1e5, 2e5], axle_x=[0.0, -4.0])
    assert mf.is_force and mf.n_dof == 0 and mf.length == 4.0
    np.testing.assert_allclose(mf.static_wheel_loads(), [1e5, 2e5])
    assert mf.eigenfrequencies().size == 0


def test_library_loading_and_errors(tmp_path):
    assert {"h20_44", "half_car", "quarter_car", "sprung_mass"} <= set(vehicles.available())
    assert vehicles.load("h20-44").n_dof == 7
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\n[[body]]\nname = "b"\n[[wheel]]\nbody = "b"\nkt = 1e5\n')
    with pytest.raises(ValueError, match="'mass'"):
        vehicles.load(bad)
    bad.write_text('name = "x"\n[[body]]\nname = "b"\nmass = 1.0\nwheels = 2\n'
                   '[[wheel]]\nbody = "b"\nkt = 1e5\n')
    with pytest.raises(ValueError, match="wheels"):
        vehicles.load(bad)
    with pytest.raises(ValueError, match="vehicle must be one of"):
        vehicles.load("bicycle")
    with pytest.raises(ValueError, match="m must be > 0"):
        vehicles.sprung_mass(m=-1.0)
    with pytest.raises(ValueError, match="ks"):
        vehicles.quarter_car(ks=0.0)
    with pytest.raises(ValueError, match="P"):
        vehicles.moving_force(-5.0)


def test_h20_44_weight_against_aashto_h20():
    # the seed's H20-44 (Table 1 masses) against AASHTO's H20: 8 / 32 kip axles
    # (1 kip = 4448.2216 N): 2.6 % heavier, as its docstring and data file say
    p = vehicles.h20_44().static_wheel_loads()
    front, rear = p[:2].sum(), p[2:].sum()
    assert front == pytest.approx(36.5e3, abs=50) and rear == pytest.approx(146.0e3, abs=50)
    aashto = 40 * 4448.2216
    assert (front + rear) / aashto - 1 == pytest.approx(0.026, abs=0.001)
    assert front / (front + rear) == pytest.approx(0.2, rel=1e-9)
    assert "2.6 %" in vehicles.h20_44.__doc__
