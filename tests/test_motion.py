"""Motion: prescribed speed profiles (braking), travel in -x, several vehicles.

References computed here, outside the code under test: constant-acceleration
kinematics, the steady load transfer of a braking rigid-road vehicle (statics of
the pitching body), and the superposition of single-vehicle moving-force runs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import vbi_backends as vbi
from vbi_backends.motion import SpeedProfile


def beam(length: float = 10.0):
    return vbi.bridges.beam(spans=(length,), n_elements=10, damping=0.02)


# ---- the speed profile ---------------------------------------------------------------
def test_ramp_kinematics_vs_closed_form():
    v0, v1, d, t0 = 25.0, 10.0, 60.0, 0.4
    prof = SpeedProfile.ramp(v0, v1, distance=d, t_start=t0)
    a = (v1**2 - v0**2) / (2 * d)
    T = (v1 - v0) / a
    t = np.linspace(0.0, t0 + T + 2.0, 501)
    tau = np.clip(t - t0, 0.0, T)
    ref = v0 * np.minimum(t, t0) + v0 * tau + 0.5 * a * tau**2 + v1 * np.maximum(t - t0 - T, 0)
    np.testing.assert_allclose(prof.distance(t), ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(prof.speed(t), v0 + a * tau, rtol=0, atol=1e-12)
    inside = (t > t0 + 1e-9) & (t < t0 + T - 1e-9)
    np.testing.assert_allclose(prof.acceleration(t)[inside], a, rtol=1e-12)
    assert np.all(prof.acceleration(t[t < t0]) == 0)
    for dd in (5.0, 10.0, 40.0, 70.0, 120.0):
        assert prof.distance(prof.time_to_travel(dd)) == pytest.approx(dd, abs=1e-9)
    by_time = SpeedProfile.ramp(v0, v1, duration=T, t_start=t0)
    np.testing.assert_allclose(by_time.distance(t), ref, rtol=0, atol=1e-12)


def test_front_x_and_duration_with_a_profile():
    veh = vbi.vehicles.moving_force([1e5, 1e5], [0.0, -4.0])
    prof = SpeedProfile.ramp(10.0, 20.0, duration=2.0)
    sc = vbi.Scenario(bridge=beam(), passes=[vbi.VehiclePass(veh, profile=prof)],
                      bumps=[vbi.Bump(x=8.0, height=0.01, length=0.5)])
    assert sc.passes[0].speed == 10.0  # speed = v(0)
    np.testing.assert_allclose(sc.passes[0].front_x([0.0, 1.0, 3.0]),
                               [4.0, 4.0 + 12.5, 4.0 + 30.0 + 20.0])
    # rear wheel leaves the deck after approach (4 m) + 10 m = 14 m: 10 t + 2.5 t^2 = 14
    t_exit = (-10 + math.sqrt(100 + 4 * 2.5 * 14)) / 5.0
    assert sc.duration == pytest.approx(t_exit, rel=1e-12)
    # the bump term of the default step uses the highest speed of the pass
    assert sc.excitation_time_step() == pytest.approx(0.5 / 20.0 / 20.0)


def test_constant_profile_equals_constant_speed():
    veh = vbi.vehicles.h20_44()
    kw = dict(bridge=beam(15.0), approach=veh.length, retained_modes=2, dt=2e-3)
    a = vbi.simulate(vbi.Scenario(vehicle=veh, speed=15.0, **kw), "planar")
    prof = SpeedProfile.table([0.0, 1.0], [15.0, 15.0])
    b = vbi.simulate(vbi.Scenario(passes=[vbi.VehiclePass(veh, profile=prof)], **kw),
                     "planar")
    # Two code paths, one motion: x = v t against the profile's integral d_k + v (t - t_k);
    # they differ by the rounding of those few operations, <= 4 eps |x| (1 ulp measured).
    eps = np.finfo(float).eps
    dx = 4 * eps * np.max(np.abs(a.wheel_x))
    np.testing.assert_allclose(b.wheel_x, a.wheel_x, rtol=0, atol=dx)
    # The forces respond to a position change through the deck interpolation
    # (|dP/dx| dx, dP/dx = (dP/dt) / v) and carry each step's round-off through the stable
    # Newmark recursion, accumulating at worst linearly: nt eps max|P| (measured: 2.9e-11 N,
    # 1 ulp, on an AVX2 machine; bound 2.1e-8 N).
    P = a.contact_force
    dpdx = np.max(np.abs(np.diff(P, axis=0))) / a.dt / 15.0
    tol = P.shape[0] * eps * np.max(np.abs(P)) + dpdx * dx
    np.testing.assert_allclose(b.contact_force, P, rtol=0, atol=tol)


# ---- braking: inertial pitch moment ---------------------------------------------------
@pytest.mark.parametrize("backend", ["planar", "coupled-fem", "modal"])
def test_braking_axle_load_transfer_vs_closed_form(backend):
    veh = vbi.vehicles.h20_44()
    h, v0, v1, a = 1.6, 20.0, 5.0, -3.0
    prof = SpeedProfile.ramp(v0, v1, duration=(v1 - v0) / a, t_start=0.5)
    p = vbi.VehiclePass(veh, profile=prof, cg_height=h)
    sc = vbi.Scenario(bridge=beam(), passes=[p], approach=110.0, retained_modes=1)
    res = vbi.simulate(sc, backend)
    wx = np.array([veh.wheel_x[int(np.argmin(abs(veh.wheel_x - x)))] for x in
                   res.wheel_x[0] - res.wheel_x[0].max()])
    front = np.isclose(wx, 0.0)
    dP = res.contact_force - res.static_wheel_load[None, :]
    dP_front = dP[:, front].sum(axis=1)
    dP_rear = dP[:, ~front].sum(axis=1)
    # statics of the pitching body (the only body with a pitch DOF): the moment
    # m_b a h is carried by the two suspension lines (at the axles), so the front axle
    # gains -m_b a h / wheelbase, the rear loses as much
    m_b = next(b.mass for b in veh.spec.bodies if f"{b.name}.pitch" in veh.dof_names)
    wheelbase = veh.length
    ref = -m_b * a * h / wheelbase
    t_end = 0.5 + (v1 - v0) / a
    i = int(np.searchsorted(res.t, t_end - 0.05))  # 4.45 s into braking: the pitch
    # transient (settling time 2.89 s to 1 %) is below 0.1 %; tolerance 0.5 % (required)
    assert np.all(res.on_deck[i] == 0)  # still on the rigid approach
    assert dP_front[i] == pytest.approx(ref, rel=5e-3)
    assert dP_rear[i] == pytest.approx(-ref, rel=5e-3)
    assert abs(dP_front[int(np.searchsorted(res.t, 0.45))]) < 1e-6 * ref  # before braking


def test_vertical_backend_has_no_pitch_so_no_load_transfer():
    veh = vbi.vehicles.h20_44()
    prof = SpeedProfile.ramp(20.0, 5.0, duration=5.0)
    sc = vbi.Scenario(bridge=beam(), approach=80.0, retained_modes=1,
                      passes=[vbi.VehiclePass(veh, profile=prof, cg_height=1.6)])
    res = vbi.simulate(sc, "vertical")
    i = int(np.searchsorted(res.t, 4.0))
    np.testing.assert_allclose(res.contact_force[i], res.static_wheel_load, rtol=1e-9)


def test_bad_motion_input():
    veh = vbi.vehicles.h20_44()
    with pytest.raises(ValueError, match=r"v1.*negative speed"):
        SpeedProfile.ramp(20.0, -2.0, duration=3.0)
    with pytest.raises(ValueError, match=r"v\[2\] = -1 m/s < 0: braking to a negative"):
        SpeedProfile.table([0, 1, 2], [10, 5, -1])
    with pytest.raises(ValueError, match="exactly one of distance"):
        SpeedProfile.ramp(20.0, 10.0)
    with pytest.raises(ValueError, match="differs from the profile"):
        vbi.VehiclePass(veh, 12.0, profile=SpeedProfile.ramp(20, 10, duration=2))
    with pytest.raises(ValueError, match="cg_height"):
        vbi.VehiclePass(veh, profile=SpeedProfile.ramp(20, 10, duration=2))
    with pytest.raises(ValueError, match="cg_height names unknown body 'cab'"):
        vbi.VehiclePass(veh, profile=SpeedProfile.ramp(20, 10, duration=2),
                        cg_height={"cab": 1.0})
    with pytest.raises(ValueError, match="direction"):
        vbi.VehiclePass(veh, 10.0, direction=0)
    stop = SpeedProfile.ramp(10.0, 0.0, distance=5.0)
    with pytest.raises(ValueError, match=r"stops .* before reaching the deck"):
        vbi.Scenario(bridge=beam(), approach=20.0,
                     passes=[vbi.VehiclePass(veh, profile=stop, cg_height=1.0)])


def test_stopping_on_the_deck_ends_when_at_rest():
    veh = vbi.vehicles.moving_force(1e5)
    stop = SpeedProfile.ramp(10.0, 0.0, distance=5.0)  # stops 5 m after the start
    sc = vbi.Scenario(bridge=beam(), approach=2.0, extra_time=0.5,
                      passes=[vbi.VehiclePass(veh, profile=stop)])
    assert sc.duration == pytest.approx(1.0 + 0.5)  # 5 m at a mean 5 m/s, + extra


# ---- several vehicles ----------------------------------------------------------------
def test_several_moving_forces_superpose_exactly():
    br = beam(20.0)
    lorry = vbi.vehicles.moving_force([6e4, 1.2e5], [0.0, -5.0])
    car = vbi.vehicles.moving_force([8e3, 8e3], [0.0, -2.5])
    approach = 10.0
    passes = [
        vbi.VehiclePass(lorry, 15.0, start=0.0),                       # +x
        vbi.VehiclePass(car, 20.0, start=-12.0),                       # following
        vbi.VehiclePass(car, 18.0, start=approach + 20.0 + 2.5 + 3.0,  # opposing, -x
                        direction=-1, lane_offset=-1.8),
        vbi.VehiclePass(lorry, profile=SpeedProfile.ramp(14.0, 8.0, duration=1.5),
                        start=1.0, lane_offset=3.5),                   # braking, side by side
    ]
    kw = dict(bridge=br, approach=approach, dt=1e-3, retained_modes=3)
    both = vbi.simulate(vbi.Scenario(passes=passes, **kw), "planar")
    singles = [vbi.simulate(vbi.Scenario(passes=[p], **kw), "planar") for p in passes]
    n = min(len(r.t) for r in singles)
    total = sum(r.displacement[:n] for r in singles)
    # a linear system under the same loads on the same time grid: exact to round-off
    scale = np.abs(total).max()
    assert scale > 0
    np.testing.assert_allclose(both.displacement[:n], total, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(both.static_displacement[:n],
                               sum(r.static_displacement[:n] for r in singles),
                               rtol=0, atol=1e-9 * scale)
    # the opposing vehicle really travels in -x, front axle first
    w = np.flatnonzero(both.wheel_pass == 2)
    assert np.all(np.diff(both.wheel_x[:, w[0]]) < 0)
    assert both.wheel_x[0, w[0]] < both.wheel_x[0, w[1]]
    # all four are on the deck together at some time
    on = np.array([both.on_deck[:, both.wheel_pass == k].any(axis=1) for k in range(4)])
    assert on.all(axis=0).any()


def test_overlapping_vehicles_at_start_are_refused():
    veh = vbi.vehicles.h20_44()
    with pytest.raises(ValueError, match=r"passes\[0\] and passes\[1\] overlap at start"):
        vbi.Scenario(bridge=beam(), approach=10.0,
                     passes=[vbi.VehiclePass(veh, 10.0), vbi.VehiclePass(veh, 12.0, start=2.0)])
    # side by side (lanes 3.6 m apart) and following with a gap are fine
    vbi.Scenario(bridge=beam(), approach=10.0,
                 passes=[vbi.VehiclePass(veh, 10.0),
                         vbi.VehiclePass(veh, 10.0, lane_offset=3.6),
                         vbi.VehiclePass(veh, 10.0, start=-6.0)])


def test_opposing_vehicle_must_start_beyond_the_deck():
    veh = vbi.vehicles.moving_force(1e5)
    with pytest.raises(ValueError, match="direction=-1"):
        vbi.Scenario(bridge=beam(), approach=5.0,
                     passes=[vbi.VehiclePass(veh, 10.0, start=12.0, direction=-1)])


def test_scenario_file_passes_with_profiles_and_opposing_travel():
    from vbi_backends.scenario_io import scenario_from_dict

    data = {"bridge": {"type": "beam", "spans": [20.0], "n_elements": 10},
            "passes": [
                {"type": "h20_44", "speed_profile": {"v0": 20.0, "v1": 10.0, "distance": 30.0},
                 "cg_height": 1.6},
                {"type": "h20_44", "speed": 15.0, "direction": -1, "start": 120.0,
                 "lane_offset": -3.6},
                {"type": "moving_force", "P": 1e5,
                 "speed_profile": {"t": [0.0, 2.0], "v": [10.0, 30.0]}, "lane_offset": 3.6}],
            "road": {"class": "A", "seed": 4, "dx": 0.1},
            "settings": {"approach": 50.0}}
    sc = scenario_from_dict(data)[0]
    p0, p1, p2 = sc.passes
    assert p0.profile.v == (20.0, 10.0) and p0.speed == 20.0 and p0.cg_height == 1.6
    assert p1.direction == -1 and p2.profile.t == (0.0, 2.0)
    x0, x1 = sc.road_extent()
    assert sc.road.x[0] <= x0 and sc.road.x[-1] >= x1 >= 120.0  # to the opposing start
    bad = {**data, "passes": [{"type": "h20_44", "cg_height": 1.0,
                               "speed_profile": {"v0": 20.0, "v1": -1.0, "duration": 2.0}}]}
    with pytest.raises(ValueError, match=r"passes\[0\] speed_profile.*negative speed"):
        scenario_from_dict(bad)


def test_generated_road_covers_an_accelerating_lead_vehicle():
    # regression: the generated road's length assumed each pass keeps its speed at t = 0,
    # so a lead vehicle accelerating while a slower one is still on the deck ran off it
    from vbi_backends.scenario_io import scenario_from_dict

    data = {"bridge": {"type": "beam", "spans": [20.0], "n_elements": 10},
            "passes": [{"type": "moving_force", "P": 1e5, "lane_offset": 3.6,
                        "speed_profile": {"t": [0.0, 2.0], "v": [10.0, 30.0]}},
                       {"type": "moving_force", "P": 1e5, "speed": 10.0}],
            "road": {"class": "A", "seed": 4, "dx": 0.1},
            "settings": {"approach": 20.0}}
    sc = scenario_from_dict(data)[0]
    assert sc.road.x[-1] >= sc.road_extent()[1] > 90.0


@pytest.mark.parametrize("backend", ["planar", "coupled-fem"])
def test_opposing_crossing_mirrors_a_forward_one(backend):
    # a symmetric beam, the vehicle and a bump mirrored about midspan: travelling in -x
    # gives the forward crossing's midspan history (exact up to round-off)
    veh = vbi.vehicles.h20_44()
    br = beam(20.0)
    approach = veh.length
    c = approach + 10.0  # road x of midspan
    kw = dict(bridge=br, approach=approach, retained_modes=3, dt=1e-3,
              tyre_patch="vehicle")
    fwd = vbi.Scenario(passes=[vbi.VehiclePass(veh, 18.0)],
                       bumps=[vbi.Bump(x=c - 4.0, height=0.02, length=0.6)], **kw)
    back = vbi.Scenario(passes=[vbi.VehiclePass(veh, 18.0, start=2 * c, direction=-1)],
                        bumps=[vbi.Bump(x=c + 4.0, height=0.02, length=0.6)], **kw)
    a, b = vbi.simulate(fwd, backend), vbi.simulate(back, backend)
    assert a.t.size == b.t.size
    mid = int(np.argmin(abs(a.output_x - 10.0)))
    scale = np.abs(a.displacement[:, mid]).max()
    np.testing.assert_allclose(b.displacement[:, mid], a.displacement[:, mid], rtol=0,
                               atol=1e-8 * scale)
    np.testing.assert_allclose(b.contact_force, a.contact_force, rtol=0,
                               atol=1e-8 * a.contact_force.max())
