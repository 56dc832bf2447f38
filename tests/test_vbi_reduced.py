"""Verification of the ``planar`` and ``vertical`` backends against closed forms and
independent references (series solution, ``solve_ivp``)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import vbi_backends as vbi

E, I, MU, L = 3.5e10, 1.3901, 18358.0, 25.0
EI = E * I


@pytest.fixture(scope="module")
def beam50():
    return vbi.bridges.beam(spans=[L], EI=EI, mass_per_length=MU, n_elements=50)


def fryba_midspan(t: np.ndarray, v: float, P: float, n_modes: int = 200) -> np.ndarray:
    """Fryba's series for a constant force P (N, downward) crossing an undamped simply
    supported beam from rest: midspan deflection (m, up +)."""
    w = np.zeros_like(t)
    for j in range(1, n_modes + 1):
        wj = (j * math.pi / L) ** 2 * math.sqrt(EI / MU)
        oj = j * math.pi * v / L
        qj = -(2 * P / (MU * L)) / (wj**2 - oj**2) * (np.sin(oj * t) - oj / wj * np.sin(wj * t))
        w += qj * math.sin(j * math.pi / 2)
    return w


@pytest.mark.parametrize("speed", [10.0, 30.0])
def test_moving_force_vs_fryba(beam50, speed):
    P = 1e5
    sc = vbi.Scenario(bridge=beam50, vehicle=vbi.vehicles.moving_force(P), speed=speed)
    res = vbi.simulate(sc, "planar")
    on = res.t <= L / speed
    ref = fryba_midspan(res.t[on], speed, P)
    w = res.bridge_displacement(L / 2)[on]
    # issue tolerance 0.5 % on the peak; measured ~5e-5: FE frequency error (h^4) and
    # Newmark period error (w dt)^2/12 with the default dt = 1/(20 f5)
    assert w.min() == pytest.approx(ref.min(), rel=5e-3)
    # whole history within 0.1 % of the peak (measured 2e-4)
    assert np.max(np.abs(w - ref)) < 1e-3 * np.max(np.abs(ref))


def test_crawl_speed_gives_static_deflection(beam50):
    P = 1e5
    v = 0.2
    sc = vbi.Scenario(bridge=beam50, vehicle=vbi.vehicles.moving_force(P), speed=v,
                      retained_modes=1)
    res = vbi.simulate(sc, "vertical")
    w_static = P * L**3 / (48 * EI)
    # quasi-static reference from influence lines (nodally exact Hermite beam); sampled
    # at the time steps, the force passes within v dt / 2 = 1.2 mm of midspan, where the
    # influence line is flat to (dx / L)^2 ~ 1e-8
    assert -res.bridge_displacement(L / 2, static=True).min() == pytest.approx(w_static,
                                                                               rel=1e-7)
    # dynamic: the speed parameter alpha = v / (2 f1 L) = 1e-3 bounds the amplification
    # (DAF - 1 = O(alpha)), so 3e-3 is a strict bound
    assert -res.bridge_displacement(L / 2).min() == pytest.approx(w_static, rel=3e-3)
    assert res.daf() == pytest.approx(1.0, abs=3e-3)


SPRUNG = {"mv": 5750.0, "kv": 1595e3, "v": 25.0, "g": 9.81}


@pytest.fixture(scope="module")
def sprung_reference():
    """Independent modal model: 15 sine modes + the sprung mass, solve_ivp DOP853 at
    rtol 1e-10 (dense output); returns midspan deflection and mass displacement."""
    mv, kv, v, g = SPRUNG["mv"], SPRUNG["kv"], SPRUNG["v"], SPRUNG["g"]
    n_modes = 15
    j = np.arange(1, n_modes + 1)
    wj = (j * math.pi / L) ** 2 * math.sqrt(EI / MU)

    def rhs(t, y):
        q, qd, z, zd = y[:n_modes], y[n_modes:2 * n_modes], y[-2], y[-1]
        phi = np.sin(j * math.pi * v * t / L)
        spring = kv * (phi @ q - z)
        return np.concatenate([qd, -wj**2 * q - (2 / (MU * L)) * (mv * g + spring) * phi,
                               [zd, spring / mv]])

    sol = solve_ivp(rhs, (0, L / v), np.zeros(2 * n_modes + 2), method="DOP853",
                    rtol=1e-10, atol=1e-14, dense_output=True)

    def at(t):
        y = sol.sol(t)
        return np.sin(j * math.pi / 2) @ y[:n_modes], y[-2]

    return at


@pytest.mark.parametrize("backend", ["planar", "vertical"])
def test_sprung_mass_vs_modal_solve_ivp(beam50, sprung_reference, backend):
    mv, kv, v, g = SPRUNG["mv"], SPRUNG["kv"], SPRUNG["v"], SPRUNG["g"]
    sc = vbi.Scenario(bridge=beam50, vehicle=vbi.vehicles.sprung_mass(m=mv, k=kv), speed=v,
                      gravity=g)
    res = vbi.simulate(sc, backend)
    on = res.t <= L / v
    w_ref, z_ref = sprung_reference(res.t[on])
    w = res.bridge_displacement(L / 2)[on]
    z = res.vehicle_displacement[on, 0]
    # modal truncation after 15 modes (~1/(3*15^3) of the static part) + Newmark phase
    # error: measured 2e-4 (deck) and 5e-5 (mass); 1e-3 of the peak leaves 5x margin
    assert np.max(np.abs(w - w_ref)) < 1e-3 * np.max(np.abs(w_ref))
    assert np.max(np.abs(z - z_ref)) < 1e-3 * np.max(np.abs(z_ref))
    # the contact force is the weight + the spring force, never tensile here
    assert np.all(res.in_contact)
    w_wheel = np.asarray(beam50.deck_interpolation(res.wheel_x[on, 0]) @ res.dof_history[on].T
                         ).diagonal()
    np.testing.assert_allclose(res.contact_force[on, 0], mv * g + kv * (w_wheel - z), rtol=1e-9)


@pytest.mark.parametrize("vehicle, alpha", [("force", 0.0), ("sprung", 0.0),
                                            ("sprung", -0.1)])
def test_newmark_time_step_convergence_order_two(vehicle, alpha):
    br = vbi.bridges.beam(spans=[L], EI=EI, mass_per_length=MU, n_elements=20)
    _, ph = br.eigen(1)
    proj = br.M @ ph[:, 0]  # first modal coordinate (M-orthonormal shapes)
    veh = vbi.vehicles.moving_force(1e5) if vehicle == "force" else vbi.vehicles.sprung_mass()

    def run(dt):
        sc = vbi.Scenario(bridge=br, vehicle=veh, speed=25.0, retained_modes=1, dt=dt)
        return vbi.simulate(sc, "planar", store_dofs=True, alpha=alpha)

    dt0 = run(None).metadata["dt_max"]
    ref = run(dt0 / 256).dof_history @ proj
    ks = [2, 4, 8, 16]
    errs = []
    for k in ks:
        q1 = run(dt0 / k).dof_history @ proj
        a, b = q1[::k], ref[::256]
        n = min(len(a), len(b))
        errs.append(np.max(np.abs(a[:n] - b[:n])))
    slope = np.polyfit(np.log(np.array(ks, float) ** -1), np.log(errs), 1)[0]
    # Newmark average acceleration and HHT-alpha are second order (measured 1.99-2.00).
    # Measured on the first modal coordinate:
    # the nodal history also contains FE modes with w dt >> 1 that the trapezoidal rule
    # does not resolve (not in its asymptotic range), which would mask the order.
    assert abs(slope - 2.0) < 0.1, (slope, errs)


def quarter_car_bump_reference(qc, bump, v, g, t_end):
    """Quarter car on a rigid road over a bump with unilateral tyre, solve_ivp with events
    for lift-off (force reaches 0 decreasing) and landing (force reaches 0 increasing)."""
    ms, mu = qc.M[0, 0], qc.M[1, 1]
    ks, cs, kt = qc.K[0, 0], qc.C[0, 0], qc.kt[0]
    p0 = qc.static_wheel_loads(g)[0]

    def road(t):
        return bump.elevation(np.array([v * t]))[0][0]

    def tyre(t, y):
        return p0 + kt * (road(t) - y[2])

    def rhs(t, y, contact):
        fs = ks * (y[2] - y[0]) + cs * (y[3] - y[1])
        p = tyre(t, y) if contact else 0.0
        return [y[1], fs / ms, y[3], (-fs + p - p0) / mu]

    t, y, contact = 0.0, np.zeros(4), True
    segments, events = [], []
    while t < t_end:
        def ev(tt, yy, c):
            return tyre(tt, yy)

        ev.terminal = True
        ev.direction = -1 if contact else 1
        sol = solve_ivp(rhs, (t, t_end), y, args=(contact,), method="DOP853", rtol=1e-11,
                        atol=1e-13, events=ev, dense_output=True, max_step=1e-3)
        segments.append((t, sol.t[-1], sol.sol, contact))
        if sol.status != 1:
            break
        t, y = sol.t_events[0][0], sol.y_events[0][0]
        events.append(t)
        contact = not contact

    def force(tt):
        out = np.zeros_like(tt)
        for a, b, s, c in segments:
            sel = (tt >= a) & (tt <= b)
            if c and np.any(sel):
                out[sel] = np.maximum(0.0, [tyre(x, yy) for x, yy in zip(tt[sel], s(tt[sel]).T)])
        return out

    return force, events


def test_liftoff_quarter_car_bump_vs_solve_ivp():
    # very stiff deck: f1 = 200 Hz, static deflection under the car ~4e-8 m << the
    # 17 mm static tyre compression, so a rigid road is the reference
    Ld, md = 10.0, 1e4
    eid = (2 * math.pi * 200 / (math.pi / Ld) ** 2) ** 2 * md
    br = vbi.bridges.beam(spans=[Ld], EI=eid, mass_per_length=md, n_elements=10)
    qc = vbi.vehicles.quarter_car(ct=0.0)
    bump = vbi.Bump(x=4.0, height=0.05, length=0.5)
    v, g = 20.0, 9.81
    sc = vbi.Scenario(bridge=br, vehicle=qc, speed=v, bumps=[bump], gravity=g,
                      retained_modes=1)
    res = vbi.simulate(sc, "planar")
    force, events = quarter_car_bump_reference(qc, bump, v, g, Ld / v)
    assert len(events) == 2  # one lift-off, one landing
    lo = res.liftoff()
    assert lo.count[0] == 1
    t_off, t_land = lo.intervals[0][0]
    dt = res.dt
    # the sampled interval is bracketed by the event times to within one step
    assert abs(t_off - events[0]) <= dt and abs(t_land - events[1]) <= dt
    assert lo.duration[0] == pytest.approx(events[1] - events[0], abs=2 * dt)
    inside = res.t < Ld / v - dt
    ref = force(res.t[inside])
    # second-order Newmark with dt = 0.25 ms: measured 2e-4 P0 away from the events;
    # within one step of an event the sampled force can differ by the force change in one
    # step (the kink), so compare away from them
    near = np.min(np.abs(res.t[inside][:, None] - np.array(events)[None, :]), axis=1) < 2 * dt
    p0 = qc.static_wheel_loads(g)[0]
    err = np.abs(res.contact_force[inside, 0] - ref)
    assert np.max(err[~near]) < 5e-3 * p0
    assert np.max(err[near]) < 0.1 * p0
    assert np.all(res.contact_force >= 0)
    assert not np.any(res.in_contact[(res.t > events[0] + dt) & (res.t < events[1] - dt), 0])


class _Road(SimpleNamespace):
    pass


def test_planar_and_vertical_agree_for_a_single_sprung_mass(beam50):
    rng = np.random.default_rng(7)
    x = np.arange(0.0, 60.0, 0.05)
    # smooth synthetic roughness: a few seeded sinusoids, wavelengths 2-20 m, amplitude mm
    z = sum(1e-3 * rng.uniform(0.5, 1.0) * np.sin(2 * math.pi * x / lam + rng.uniform(0, 6))
            for lam in (2.0, 5.0, 11.0, 20.0))
    road = _Road(x=x, z=z)
    sc = vbi.Scenario(bridge=beam50, vehicle=vbi.vehicles.sprung_mass(c=2e3), speed=20.0,
                      road=road, approach=10.0)
    a = vbi.simulate(sc, "planar")
    b = vbi.simulate(sc, "vertical")
    # the same 1-DOF model through both reductions: identical to round-off
    np.testing.assert_allclose(a.displacement, b.displacement, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(a.contact_force, b.contact_force, rtol=1e-12)
    assert a.daf() == pytest.approx(b.daf(), rel=1e-12)
    assert a.metadata["backend"] == "planar" and b.metadata["backend"] == "vertical"


def test_planar_lumped_wheel_reads_average_of_tracks(beam50):
    x = np.arange(0.0, 60.0, 0.05)
    zl = 2e-3 * np.sin(2 * math.pi * x / 7.0)
    zr = 1e-3 * np.cos(2 * math.pi * x / 3.0)
    tracks = _Road(x=x, y=np.array([-0.915, 0.915]), z=np.stack([zr, zl]))
    avg = _Road(x=x, z=0.5 * (zl + zr))
    veh = vbi.vehicles.h20_44()
    r1 = vbi.simulate(vbi.Scenario(bridge=beam50, vehicle=veh, speed=20.0, road=tracks,
                                   approach=10.0), "planar")
    r2 = vbi.simulate(vbi.Scenario(bridge=beam50, vehicle=veh, speed=20.0, road=avg,
                                   approach=10.0), "planar")
    # documented rule: the lumped axle sees the mean of its left and right tracks
    np.testing.assert_allclose(r1.contact_force, r2.contact_force, rtol=1e-10)
    np.testing.assert_allclose(r1.displacement, r2.displacement, rtol=1e-10, atol=1e-13)


def test_two_vehicles_superpose_for_moving_forces(beam50):
    f1 = vbi.VehiclePass(vbi.vehicles.moving_force(1e5), speed=20.0, start=0.0)
    f2 = vbi.VehiclePass(vbi.vehicles.moving_force(5e4), speed=20.0, start=-8.0)
    both = vbi.simulate(vbi.Scenario(bridge=beam50, passes=[f1, f2], approach=0.0), "planar")
    t = both.t
    one = vbi.simulate(vbi.Scenario(bridge=beam50, passes=[f1], approach=0.0,
                                    extra_time=t[-1] - 25.0 / 20.0), "planar")
    two = vbi.simulate(vbi.Scenario(bridge=beam50, passes=[f2], approach=0.0), "planar")
    n = min(len(one.t), len(two.t), len(t))
    # a linear bridge under prescribed forces: superposition to round-off
    np.testing.assert_allclose(both.displacement[:n, 0],
                               one.displacement[:n, 0] + two.displacement[:n, 0],
                               rtol=1e-9, atol=1e-14)
    assert both.contact_force.shape[1] == 2
    np.testing.assert_array_equal(both.wheel_pass, [0, 1])


def test_hht_alpha_and_penalty_contact_options(beam50):
    veh = vbi.vehicles.h20_44()
    sc = vbi.Scenario(bridge=beam50, vehicle=veh, speed=20.0, approach=10.0)
    base = vbi.simulate(sc, "planar")
    hht = vbi.simulate(sc, "planar", alpha=-0.05)
    # HHT damps only the high modes; the low-frequency deck response changes by O(alpha
    # (w dt)^2): 0.5 % on the DAF is a loose bound
    assert hht.daf() == pytest.approx(base.daf(), rel=5e-3)
    stiff = vbi.simulate(sc, "planar", contact_stiffness=1e12)
    # a penalty spring 1e6 x stiffer than the tyre changes the series stiffness by 1e-6
    np.testing.assert_allclose(stiff.contact_force, base.contact_force, rtol=1e-4)
    soft = vbi.simulate(sc, "planar", contact_stiffness=1e6)
    assert soft.metadata["contact_stiffness"] == 1e6
    assert not np.allclose(soft.contact_force, base.contact_force, rtol=1e-4)


def test_half_car_two_wheels_vs_modal_solve_ivp(beam50):
    """Two contact wheels coupled through the deck (off-diagonal Schur terms): a pitch-
    plane truck with the half-car matrices written out by hand, 10 beam modes, solve_ivp."""
    mb, ip, mf, mr = 17000.0, 9e4, 600.0, 1000.0
    s = 4.27
    a = 3.4863294117647055
    b = s - a
    ksf, ksr, csf, csr, ktf, ktr = 2.32e5, 7.46e5, 5e4, 7e4, 1.57e6, 3.14e6
    g, v = 9.81, 20.0

    def sym(kf, kr):
        return np.array([[kf + kr, kf * a - kr * b, -kf, -kr],
                         [kf * a - kr * b, kf * a * a + kr * b * b, -kf * a, kr * b],
                         [-kf, -kf * a, kf, 0], [-kr, kr * b, 0, kr]])

    mv, kv, cv = np.diag([mb, ip, mf, mr]), sym(ksf, ksr), sym(csf, csr)
    p0 = np.array([(mf + mb * b / s) * g, (mr + mb * a / s) * g])
    kt = np.array([ktf, ktr])
    nm = 10
    j = np.arange(1, nm + 1)
    wj = (j * math.pi / L) ** 2 * math.sqrt(EI / MU)

    def phis(t):
        x = np.array([v * t, v * t - s])  # front, rear (bridge coordinates)
        on = (x >= 0) & (x <= L)
        return np.where(on[:, None], np.sin(np.outer(x, j) * math.pi / L), 0.0)

    def rhs(t, y):
        q, qd, z, zd = y[:nm], y[nm:2 * nm], y[2 * nm:2 * nm + 4], y[2 * nm + 4:]
        phi = phis(t)
        p = p0 + kt * (phi @ q - z[2:])
        f = np.array([0.0, 0.0, p[0] - p0[0], p[1] - p0[1]])
        return np.concatenate([qd, -wj**2 * q - (2 / (MU * L)) * (phi.T @ p), zd,
                               np.linalg.solve(mv, f - cv @ zd - kv @ z)])

    t_end = (s + L) / v
    sol = solve_ivp(rhs, (0, t_end), np.zeros(2 * nm + 8), method="DOP853", rtol=1e-8,
                    atol=1e-12, dense_output=True)
    veh = vbi.vehicles.half_car(ct_front=0.0, ct_rear=0.0)  # the reference has no ct
    res = vbi.simulate(vbi.Scenario(bridge=beam50, vehicle=veh, speed=v, gravity=g),
                       "planar")
    np.testing.assert_allclose(res.static_wheel_load, p0, rtol=1e-12)
    on = res.t <= t_end
    y = sol.sol(res.t[on])
    w_ref = np.sin(j * math.pi / 2) @ y[:nm]
    # 10-mode truncation (~1e-4 of the static part) + Newmark phase error: measured
    # <= 2.2e-4 of each peak; 1e-3 leaves margin
    w = res.bridge_displacement(L / 2)[on]
    assert np.max(np.abs(w - w_ref)) < 1e-3 * np.max(np.abs(w_ref))
    for k in range(4):
        zk = res.vehicle_displacement[on, k]
        assert np.max(np.abs(zk - y[2 * nm + k])) < 1e-3 * np.max(np.abs(y[2 * nm + k])), k
    p_ref = np.array([p0 + kt * (phis(t) @ yy[:nm] - yy[2 * nm + 2:2 * nm + 4])
                      for t, yy in zip(res.t[on], y.T)])
    dp = np.max(np.abs(p_ref - p0), axis=0)
    err = np.max(np.abs(res.contact_force[on] - p_ref), axis=0)
    # the force increment is a small difference (DLC ~0.3 %) of the deck and axle
    # displacements, so its relative error is larger: measured 1.6e-3 and 2.0e-3
    assert np.all(err < 1e-2 * dp), (err, dp)


def test_influence_cache_does_not_change_results(beam50):
    sc = vbi.Scenario(bridge=beam50, vehicle=vbi.vehicles.h20_44(), speed=20.0,
                      bumps=[vbi.Bump(x=15.0, height=0.02, length=0.5)])
    a = vbi.simulate(sc, "planar", influence_cache=True)
    b = vbi.simulate(sc, "planar", influence_cache=False)
    assert a.metadata["influence_cache"] and not b.metadata["influence_cache"]
    # the same linear algebra in a different order: round-off
    np.testing.assert_allclose(a.displacement, b.displacement, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(a.contact_force, b.contact_force, rtol=1e-9)


# ---- run-in (default approach) and the excitation time step (issue 13, items 5 and 6) ----
def test_decay_rates_and_settling_time_of_a_sprung_mass():
    m, k, c = 5750.0, 1.595e6, 2.0e4
    veh = vbi.vehicles.sprung_mass(m=m, k=k, c=c)
    # underdamped single DOF: lambda = -c/(2m) +- i omega_d, so sigma = c / (2 m) exactly
    np.testing.assert_allclose(veh.decay_rates(), [c / (2 * m)] * 2, rtol=1e-10)
    assert veh.settling_time(0.01) == pytest.approx(math.log(100.0) * 2 * m / c, rel=1e-10)
    assert math.isinf(vbi.vehicles.sprung_mass().settling_time())   # undamped
    assert vbi.vehicles.moving_force(1e5).settling_time() == 0.0


def test_default_approach_rule(beam50):
    veh = vbi.vehicles.sprung_mass(m=5750.0, k=1.595e6, c=2.0e4)
    road = SimpleNamespace(x=np.arange(0.0, 400.0, 0.05), z=np.zeros(8000))
    smooth = vbi.Scenario(bridge=beam50, vehicle=veh, speed=20.0)
    assert smooth.approach == pytest.approx(veh.length)   # static start = stationary
    rough = vbi.Scenario(bridge=beam50, vehicle=veh, speed=20.0, road=road)
    assert rough.approach == pytest.approx(20.0 * math.log(100.0) * 2 * 5750.0 / 2.0e4)
    # a road too short for the rule: the longest approach it allows, with a warning
    short = SimpleNamespace(x=np.arange(0.0, 60.0, 0.05), z=np.zeros(1200))
    with pytest.warns(UserWarning, match="too short for the default run-in"):
        sc = vbi.Scenario(bridge=beam50, vehicle=veh, speed=20.0, road=short)
    assert 30.0 < sc.approach < 35.0


def test_default_run_in_reaches_the_stationary_response():
    """Issue 13, 5: the default approach agrees with a 200 m run-up within 1 % in DLC and
    body acceleration RMS (planar, 35 m/s, class C). Paired: both runs cross the SAME road
    section on the deck (the long road shifted), so the difference is only the residual
    start transient (bounded by the rule's 1 % amplitude), not sampling scatter; the old
    default (approach = vehicle length) is checked to fail the same test."""
    import roadsurf as rs

    br = vbi.bridges.beam(spans=[25.0], EI=4.865e10, mass_per_length=18358.0, n_elements=10,
                          damping=0.02)
    veh = vbi.vehicles.h20_44()
    kw = dict(bridge=br, vehicle=veh, speed=35.0, retained_modes=3)
    out = []
    for seed in range(12):
        long = rs.tracks(rs.ISO8608("C"), [-0.915, 0.915], 200 + 25 + veh.length + 3.0, 0.05,
                         seed=seed)

        def on(approach, long=long):
            return rs.Tracks(x=long.x - (200.0 - approach), y=long.y, z=long.z)

        ref = vbi.simulate(vbi.Scenario(road=long, approach=200.0, **kw), "planar")
        default = vbi.Scenario(road=long, **kw).approach
        got = vbi.simulate(vbi.Scenario(road=on(default), **kw), "planar")
        old = vbi.simulate(vbi.Scenario(road=on(veh.length), approach=veh.length, **kw),
                           "planar")
        out.append([[float(np.nanmax(r.dlc())), r.body_acceleration_rms()]
                    for r in (got, ref, old)])
    out = np.array(out)                        # (seed, run, metric)
    mean = out.mean(axis=0)
    assert default > 100.0                     # 4.27 m + 35 m/s * 2.89 s
    np.testing.assert_allclose(mean[0], mean[1], rtol=0.01)
    assert np.max(np.abs(out[:, 0] / out[:, 1] - 1)) < 0.01     # and seed by seed
    assert np.max(np.abs(out[:, 2] / out[:, 1] - 1)) > 0.05     # the old default did not


def test_bump_peak_force_converges_with_the_default_time_step():
    """Issue 13, 6: the default dt resolves the shortest bump (20 steps per bump
    duration). Newmark is second order, so halving dt quarters the error: the default is
    checked against dt / 8 (error ~ 1/64 of the default's) and shown to converge."""
    br = vbi.bridges.beam(spans=[25.0], EI=4.865e10, mass_per_length=18358.0, n_elements=20,
                          damping=0.02)
    veh = vbi.vehicles.h20_44()
    bump = vbi.Bump(x=veh.length + 12.5, height=0.02, length=0.2)
    kw = dict(bridge=br, vehicle=veh, speed=20.0, bumps=[bump], retained_modes=2)
    sc = vbi.Scenario(**kw)
    dt, _ = sc.time_step()
    assert dt == pytest.approx(0.2 / 20.0 / 20)           # the bump sets it
    old = 1 / (20 * max(np.max(veh.planar().eigenfrequencies()),
                        np.max(sc.bridge_frequencies())))  # the rule without excitation

    def peak(d):
        return vbi.simulate(vbi.Scenario(dt=d, **kw), "planar").contact_force.max()

    ref = peak(dt / 8)
    e1, e2 = abs(peak(dt) / ref - 1), abs(peak(dt / 2) / ref - 1)
    assert e1 < 2e-3                    # measured 0.08 %
    assert e2 < 0.5 * e1                # converging (second order: ~ e1 / 4)
    assert abs(peak(old) / ref - 1) > 0.01   # the old rule: ~4 % low


def test_default_approach_follows_a_replaced_speed(beam50):
    import dataclasses

    veh = vbi.vehicles.sprung_mass(m=5750.0, k=1.595e6, c=2.0e4)
    road = SimpleNamespace(x=np.arange(0.0, 400.0, 0.05), z=np.zeros(8000))
    sc = vbi.Scenario(bridge=beam50, vehicle=veh, speed=10.0, road=road)
    fast = dataclasses.replace(sc, speed=30.0)
    assert fast.approach == pytest.approx(3 * sc.approach)     # the rule at the new speed
    fixed = dataclasses.replace(sc, approach=50.0)
    assert dataclasses.replace(fixed, speed=30.0).approach == 50.0   # a user value stays
