"""The ``coupled-fem`` and ``modal`` backends on plate decks: verification.

Small meshes (a few hundred DOFs) so the whole file runs in well under a minute.
"""

from __future__ import annotations

import dataclasses
import math
import types
import warnings

import numpy as np
import pytest

from vbi_backends.backends import backends, get_backend, simulate
from vbi_backends.bridges import ModalBridge
from vbi_backends.bridges.deck import girder_deck, slab
from vbi_backends.bridges.frame import FrameSection
from vbi_backends.bridges.matrices import from_matrices
from vbi_backends.features import Bump
from vbi_backends.motion import VehiclePass
from vbi_backends.scenario import Scenario
from vbi_backends.vehicles import build, h20_44, moving_force

VEH = h20_44()


def narrow_slab(nx: int = 40, damping: float = 0.02):
    # beam-like: 20 m x 2.5 m x 0.6 m, nu = 0 so that D W = E t^3 W / 12 = EI exactly
    return slab(20.0, 2.5, 0.6, 3.5e10, 0.0, 2500.0, mesh=(nx, 4), damping=damping)


def harmonic_road(amplitude=0.004, wavelength=3.0, length=60.0):
    """One profile under every wheel (identical tracks), deterministic."""
    x = np.arange(0.0, length, 0.02)
    return types.SimpleNamespace(x=x, z=amplitude * np.sin(2 * math.pi * x / wavelength))


def smooth_start_road(amplitude=0.004, wavelength=3.0, length=60.0):
    """``a (1 - cos)``: zero elevation and slope at x = 0 (no initial tyre-rate transient)."""
    x = np.arange(0.0, length, 0.02)
    return types.SimpleNamespace(x=x, z=amplitude * (1 - np.cos(2 * math.pi * x / wavelength)))


def test_registered():
    names = backends()
    assert "coupled-fem" in names and "modal" in names
    assert get_backend("coupled-fem").name == "coupled-fem"


def test_narrow_slab_matches_planar():
    # symmetric vehicle centred on identical tracks: the 3D model reduces exactly to the
    # pitch-plane one; the plate differs from the beam by shear deformation and the
    # transverse curvature under the wheel lines (~0.3 %); required: DAF within 2 %
    br = narrow_slab()
    sc = Scenario(bridge=br, vehicle=VEH, speed=22.0, road=harmonic_road(), dt=1e-3)
    r3 = simulate(sc, backend="coupled-fem", penalty=None)
    r2 = simulate(sc, backend="planar")
    assert r3.daf() == pytest.approx(r2.daf(), rel=0.02)
    assert r3.displacement[:, 0].min() == pytest.approx(r2.displacement[:, 0].min(), rel=0.02)
    # axle forces: 3D left + right vs the lumped planar wheel
    ax3 = r3.contact_force[:, [0, 2]] + r3.contact_force[:, [1, 3]]
    assert np.max(np.abs(ax3 - r2.contact_force)) < 0.02 * np.max(r2.contact_force)
    # symmetric: left and right wheels carry identical forces
    assert np.allclose(r3.contact_force[:, 0], r3.contact_force[:, 1], rtol=1e-6, atol=1e-6)


def test_penalty_convergence():
    # kc in series with kt: the error of every response is O(kt / kc); fitted slope -1
    br = narrow_slab(nx=20)
    sc = Scenario(bridge=br, vehicle=VEH, speed=22.0, road=harmonic_road(0.008))
    ref = simulate(sc, backend="coupled-fem", penalty=None)
    kt = float(np.max(VEH.kt))
    factors = np.array([3.0, 10.0, 30.0, 100.0])
    errs = []
    for f in factors:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)     # soft penalties warn (tested below)
            r = simulate(sc, backend="coupled-fem", penalty=f * kt)
        errs.append(np.max(np.abs(r.contact_force - ref.contact_force)))
    errs = np.array(errs)
    assert np.all(np.diff(errs) < 0)
    slope = np.polyfit(np.log(factors), np.log(errs), 1)[0]
    assert abs(slope + 1.0) < 0.2, slope
    # the documented default (1000 kt) is within 0.5 % of the rigid contact
    r = simulate(sc, backend="coupled-fem")
    assert r.metadata["penalty"] == pytest.approx(1000 * kt)
    assert np.max(np.abs(r.contact_force - ref.contact_force)) < 5e-3 * ref.contact_force.max()


def test_soft_penalty_warns_with_error():
    br = narrow_slab(nx=10)
    sc = Scenario(bridge=br, vehicle=VEH, speed=30.0)
    kt = float(np.max(VEH.kt))
    with pytest.warns(UserWarning, match=r"penalty = .* soft .* 9.09 %"):
        simulate(sc, backend="coupled-fem", penalty=10 * kt, min_elements_per_span=1)


def test_modal_matches_coupled_fem():
    # enough modes (all up to 600 Hz): agreement within 1 % (required); the quasi-
    # static part of the dropped modes is restored by the static correction (test_modal.py)
    br = narrow_slab()
    sc = Scenario(bridge=br, vehicle=VEH, speed=22.0, road=harmonic_road())
    rf = simulate(sc, backend="coupled-fem")
    rm = simulate(sc, backend="modal", f_max=600.0)
    assert rm.metadata["n_modes"] >= 5
    assert rm.daf() == pytest.approx(rf.daf(), rel=0.01)
    assert rm.displacement[:, 0].min() == pytest.approx(rf.displacement[:, 0].min(), rel=0.01)
    assert np.max(np.abs(rm.contact_force - rf.contact_force)) < 0.01 * rf.contact_force.max()
    # moments recorded on both, same definition; curvature converges more slowly with the
    # mode count (higher modes weigh omega^2 more in curvature than in deflection): 2 %
    assert rm.bending_moment(10.0).max() == pytest.approx(rf.bending_moment(10.0).max(),
                                                          rel=0.02)
    # a single mode is the classic crude model: visibly different
    r1 = simulate(sc, backend="modal", n_modes=1)
    assert r1.metadata["n_modes"] == 1


def _undamped(veh):
    spec = veh.spec
    return build(dataclasses.replace(
        spec, springs=tuple(dataclasses.replace(s, c=0.0) for s in spec.springs),
        wheels=tuple(dataclasses.replace(w, ct=0.0) for w in spec.wheels)))


def test_energy_balance_undamped_crossing():
    # d/dt (bridge + vehicle + tyre + gravity energy) = sum_w P_w v dw/dx at the wheel (the
    # work of the traction that keeps the speed constant over the deflected deck).
    veh = _undamped(VEH)
    br = narrow_slab(nx=20, damping=0.0)
    v, dt = 25.0, 1e-3
    sc = Scenario(bridge=br, vehicle=veh, speed=v, dt=dt)
    r = simulate(sc, backend="coupled-fem", penalty=None, store_dofs=True)
    assert r.in_contact.all()
    U, q = r.dof_history, r.vehicle_displacement
    nt = len(r.t)
    # Newmark (average acceleration) velocities, exactly: v+ = -v + 2 (u+ - u) / dt
    V, Q = np.zeros_like(U), np.zeros_like(q)
    for n in range(nt - 1):
        V[n + 1] = -V[n] + 2 * (U[n + 1] - U[n]) / dt
        Q[n + 1] = -Q[n] + 2 * (q[n + 1] - q[n]) / dt
    e_b = 0.5 * np.einsum("ti,ti->t", V, (br.M @ V.T).T) + \
        0.5 * np.einsum("ti,ti->t", U, (br.K @ U.T).T)
    e_v = 0.5 * np.einsum("ti,ij,tj->t", Q, veh.M, Q) + 0.5 * np.einsum("ti,ij,tj->t", q, veh.K, q)
    xb = sc.to_bridge_x(r.wheel_x)
    P, P0 = r.contact_force, r.static_wheel_load
    w_deck, slope = np.zeros_like(P), np.zeros_like(P)
    eps = 1e-6
    for w in range(P.shape[1]):
        y = np.full(nt, r.wheel_y[w])
        w_deck[:, w] = np.einsum("ti,ti->t", br.deck_interpolation(xb[:, w], y).toarray(), U)
        dn = (br.deck_interpolation(xb[:, w] + eps, y) - br.deck_interpolation(xb[:, w] - eps, y))
        slope[:, w] = np.einsum("ti,ti->t", dn.toarray() / (2 * eps), U)
    d = (P - P0) / veh.kt
    energy = e_b + e_v + np.sum(P0 * w_deck + 0.5 * veh.kt * d**2, axis=1)
    power = np.sum(P * v * slope, axis=1)
    work = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * dt)])
    scale = np.max(np.abs(np.sum(P0 * w_deck, axis=1)))
    # the convective work is a large part of the balance (so the check is not empty) ...
    assert np.max(np.abs(energy - energy[0])) > 0.2 * scale
    # ... and the balance closes to O(dt^2) + slope-sampling error: measured 0.2 %; bound 1 %
    assert np.max(np.abs(energy - energy[0] - work)) < 0.01 * scale


def test_liftoff_over_bump_on_deck():
    # the seed's demonstration: an 8 cm x 1 m bump 8 m into the deck at 25 m/s
    br = narrow_slab()
    bump = Bump(x=VEH.length + 8.0, height=0.08, length=1.0)
    sc = Scenario(bridge=br, vehicle=VEH, speed=25.0, bumps=[bump], dt=5e-4)
    r = simulate(sc, backend="coupled-fem")
    lo = r.liftoff()
    assert lo.count[0] >= 1 and lo.count[1] >= 1           # both front wheels fly
    off = ~r.in_contact
    assert np.all(r.contact_force[off] == 0.0)             # never tensile, zero while airborne
    assert np.all(r.contact_force >= 0.0)
    # landing: the falling axle compresses the tyre beyond its static load within 0.1 s
    # (measured 1.20 P0; the axle-hop half period is 57 ms)
    t_land = lo.intervals[0][0][1]
    after = (r.t > t_land) & (r.t < t_land + 0.1)
    assert r.contact_force[after, 0].max() > 1.1 * r.static_wheel_load[0]
    # reduced reference: the planar model on the equivalent beam (same physics in 2D for a
    # symmetric vehicle on a full-width bump): same airborne interval to 2 steps, landing
    # peak of the front axle within 3 %
    r2 = simulate(sc, backend="planar")
    lo2 = r2.liftoff()
    assert lo2.count[0] == lo.count[0]
    (a0, b0), (a1, b1) = lo.intervals[0][0], lo2.intervals[0][0]
    assert abs(a0 - a1) <= 2 * r.dt and abs(b0 - b1) <= 2 * r.dt
    peak3 = (r.contact_force[after, 0] + r.contact_force[after, 1]).max()
    peak2 = r2.contact_force[(r2.t > t_land) & (r2.t < t_land + 0.1), 0].max()
    assert peak3 == pytest.approx(peak2, rel=0.03)


def test_two_lanes_superpose_for_moving_forces():
    # moving forces make the problem linear: two vehicles in two lanes = sum of the two
    br = slab(16.0, 7.0, 0.5, mesh=(16, 7))
    f = moving_force(1e5)
    pa = VehiclePass(f, 20.0, lane_offset=1.75)
    pb = VehiclePass(f, 15.0, lane_offset=-1.75, start=-3.0)
    kw = dict(bridge=br, approach=5.0, output_points=[(8.0, 1.75), (8.0, -1.75)], dt=2e-3)
    both = simulate(Scenario(passes=[pa, pb], **kw), backend="coupled-fem")
    nt = len(both.t)
    one = simulate(Scenario(passes=[pa], extra_time=both.t[-1], **kw), backend="coupled-fem")
    two = simulate(Scenario(passes=[pb], **kw), backend="coupled-fem")
    total = one.displacement[:nt] + two.displacement[:nt]
    assert np.allclose(both.displacement, total, rtol=1e-9, atol=1e-12)
    # each lane deflects more under its own vehicle
    i_left = 1 + int(np.argmin(np.abs(both.output_y[1:] - 1.75)))
    assert one.displacement[:, i_left].min() < one.displacement[:, i_left + 1].min()


def test_left_right_tracks_excite_roll():
    # different left/right tracks (a bump on the left track only): the left wheels see it,
    # the right ones only through the body roll and the deck
    br = slab(20.0, 4.0, 0.6, mesh=(20, 4))
    bump = Bump(x=VEH.length + 6.0, height=0.02, length=0.6, y_min=0.0)
    sc = Scenario(bridge=br, vehicle=VEH, speed=20.0, bumps=[bump])
    r = simulate(sc, backend="coupled-fem")
    left, right = r.contact_force[:, 0], r.contact_force[:, 1]
    assert left.max() > 1.3 * right.max()
    roll = r.vehicle_dofs.index("0:body.roll")
    assert np.max(np.abs(r.vehicle_displacement[:, roll])) > 1e-4


def test_imported_matrices_run_like_the_native_deck(tmp_path):
    # bring-your-own-bridge: the same matrices through from_matrices (triangle interpolation)
    br = slab(16.0, 3.0, 0.5, mesh=(16, 3), damping=0.02)
    X, Y = np.meshgrid(br.x_nodes, br.y_nodes)
    imp = from_matrices(br.M, br.K, br.C, coordinates=np.stack([X.ravel(), Y.ravel()], axis=1),
                        deck_dofs=br.free_index[3 * np.arange(X.size)])
    kw = dict(vehicle=VEH, speed=20.0)
    a = simulate(Scenario(bridge=br, **kw), backend="coupled-fem")
    b = simulate(Scenario(bridge=imp, **kw), backend="coupled-fem")
    # linear triangles vs bilinear quads under the moving wheels: 1 % on the midspan peak
    assert b.displacement[:, 0].min() == pytest.approx(a.displacement[:, 0].min(), rel=0.01)


def test_girder_deck_on_coupled_fem_and_modal():
    g = FrameSection.rectangle(0.4, 1.0)
    br = girder_deck([16.0], 6.0, 3, g, 0.2, 0.6, mesh=(16, 6), damping=0.02)
    sc = Scenario(bridge=br, vehicle=VEH, speed=20.0, lane_offset=0.5)
    rf = simulate(sc, backend="coupled-fem")
    rm = simulate(sc, backend="modal", n_modes=40)
    assert rf.daf() > 1.0
    assert rm.displacement[:, 0].min() == pytest.approx(rf.displacement[:, 0].min(), rel=0.02)
    # quasi-static total section moment (deck plate + girders + composite N e) at midspan
    # vs beam statics of the static wheel loads (simply supported influence line); the
    # column-centre reconstruction is exact for a load on a node, O(h) between: 2 %
    xb = sc.to_bridge_x(rf.wheel_x)
    infl = np.where((xb >= 0) & (xb <= 16.0), np.minimum(xb, 16.0 - xb) / 2, 0.0)
    m_beam = infl @ rf.static_wheel_load
    i = int(np.argmin(np.abs(rf.moment_x - 8.0)))
    assert rf.static_moment[:, i].max() == pytest.approx(m_beam.max(), rel=0.02)


def test_modal_bridge_reduction():
    br = narrow_slab(nx=10)
    mb = ModalBridge.from_bridge(br, n_modes=4)
    f, _ = br.eigen(4)
    assert mb.eigen(4)[0] == pytest.approx(f, rel=1e-12)
    assert mb.K.diagonal() == pytest.approx((2 * np.pi * f) ** 2, rel=1e-12)
    # Rayleigh damping projects to the diagonal 2 zeta omega at the two target modes
    assert mb.C.diagonal()[:2] == pytest.approx(2 * 0.02 * 2 * np.pi * f[:2], rel=1e-6)
    with pytest.raises(ValueError, match="f_max"):
        ModalBridge.from_bridge(br, f_max=0.1)
    with pytest.raises(ValueError, match="n_modes"):
        ModalBridge.from_bridge(br, n_modes=0)


def test_bad_input():
    br = narrow_slab(nx=10)
    with pytest.raises(ValueError, match="off the deck"):
        Scenario(bridge=br, vehicle=VEH, speed=20.0, lane_offset=1.0)     # wheel at y = 1.9
    sc = Scenario(bridge=br, vehicle=VEH, speed=20.0, dt=1e-3)
    with pytest.raises(ValueError, match="penalty"):
        simulate(sc, backend="coupled-fem", penalty=-1.0)
    with pytest.raises(ValueError, match=r"penalty = .*contact_mass = 5.*dt = 0.001"):
        simulate(sc, backend="coupled-fem", contact_mass=5.0)
    with pytest.raises(ValueError, match="n_modes"):
        simulate(sc, backend="modal", n_modes=0)
    coarse = slab(20.0, 2.5, 0.6, mesh=(4, 2))
    with pytest.warns(UserWarning, match="mesh too coarse.*4 elements"):
        simulate(Scenario(bridge=coarse, vehicle=VEH, speed=30.0), backend="coupled-fem")


def test_contact_mass_model_close_to_massless():
    # a light contact body (20 kg; 446 Hz resolved by dt = 0.2 ms) between tyre and penalty
    # spring changes the response only by its inertia m_c a ~ 1 % of the forces (after the
    # first 0.05 s: the contact damper meets the moving road at rest, a start-up transient)
    br = narrow_slab(nx=10)
    kt = float(np.max(VEH.kt))
    sc = Scenario(bridge=br, vehicle=VEH, speed=22.0, road=smooth_start_road(), dt=2e-4)
    a = simulate(sc, backend="coupled-fem", min_elements_per_span=1)
    b = simulate(sc, backend="coupled-fem", contact_mass=20.0, penalty=100 * kt,
                 min_elements_per_span=1)
    assert b.metadata["contact_mass"] == 20.0
    late = a.t > 0.05
    diff = np.abs(b.contact_force[late] - a.contact_force[late])
    assert np.max(diff) < 0.02 * a.contact_force.max()


@pytest.mark.slow
def test_preset_girder_bridge_two_trucks_slow():
    # the documented preset (4,168 DOFs) with two H20-44 side by side in two lanes:
    # coupled-fem vs modal (all modes up to 150 Hz) within 2 % on the midspan deflection
    from vbi_backends.bridges.presets import girder_bridge

    br = girder_bridge()
    passes = [VehiclePass(VEH, 20.0, lane_offset=1.8), VehiclePass(VEH, 20.0, lane_offset=-1.8)]
    sc = Scenario(bridge=br, passes=passes, road=harmonic_road(0.003, 5.0, 60.0))
    rf = simulate(sc, backend="coupled-fem")
    rm = simulate(sc, backend="modal", f_max=150.0)
    assert rm.displacement[:, 0].min() == pytest.approx(rf.displacement[:, 0].min(), rel=0.02)
    assert rf.in_contact.all() and rf.contact_force.shape[1] == 8


def test_docs_example_runs():
    # the tour at the top of docs/fem.md is executed as written
    from pathlib import Path

    text = (Path(__file__).parents[1] / "docs" / "fem.md").read_text()
    code = text.split("```python\n", 1)[1].split("```", 1)[0]
    ns: dict = {}
    exec(compile(code, "docs/fem.md", "exec"), ns)
    assert ns["res"].daf() > 1.0 and ns["m"][0] == pytest.approx(1e5 * 20.0 / 4, rel=1e-6)


def test_multi_span_deck_records_every_midspan():
    # default outputs: each midspan on the centre line (not the deck centre = a support)
    br = slab(20.0, 4.0, 0.5, spans=[10.0, 10.0], mesh=(20, 4))
    r = simulate(Scenario(bridge=br, vehicle=VEH, speed=20.0), backend="coupled-fem")
    assert r.output_x[:2] == pytest.approx([5.0, 15.0])
    assert r.daf() > 1.0 and r.daf(point=(15.0, 0.0)) > 1.0
