"""The independent truck references of validation/references_truck.py and small, fast
versions of the cases of validation/cases_refs.py.

The references are checked against closed forms or a second independent code; the backends
are checked against the references on short runs."""

from __future__ import annotations

import math
import sys
import types
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

R = pytest.importorskip("validation.references_truck")
vbi = pytest.importorskip("vbi_backends")
rs = pytest.importorskip("roadsurf")


def test_truck_matrices_from_the_data_match_the_library_vehicle():
    """Own assembly from the TOML data = the library's (two independent codes): the 7 3D
    and 4 pitch-plane frequencies and the static wheel loads, to round-off."""
    veh = vbi.vehicles.h20_44()
    t3, tp = R.truck_model("h20_44"), R.truck_model("h20_44", planar=True)
    assert t3.dofs == veh.dof_names
    np.testing.assert_allclose(t3.frequencies(), veh.eigenfrequencies(), rtol=1e-10)
    np.testing.assert_allclose(tp.frequencies(), veh.planar().eigenfrequencies(), rtol=1e-10)
    np.testing.assert_allclose(t3.static_loads(), veh.static_wheel_loads(), rtol=1e-10)
    # the 20 / 80 % static axle split stated by the data file
    assert t3.static_loads()[:2].sum() / t3.static_loads().sum() == pytest.approx(0.2)


def test_lever_rule_vertical_truck_matches_the_vertical_reduction():
    from validation.cases_refs import vertical_truck

    vt = vertical_truck(R.truck_model("h20_44", planar=True))
    np.testing.assert_allclose(vt.frequencies(), vbi.vehicles.h20_44().vertical()
                               .eigenfrequencies(), rtol=1e-10)
    # front share of the body: 17000 * 0.78367 / 4.27 = 3120 kg (the data file's comment)
    assert vt.M[0, 0] == pytest.approx(3120.0, rel=1e-9)


def test_coupled_reference_agrees_with_the_chain_reference():
    """The truck reference (any linear truck, numba right-hand side) against the older
    chain-vehicle reference of validation/references.py on a quarter truck crossing the
    beam: two independent integrations of the same equations (both DOP853, rtol 1e-9 and
    1e-10: agreement to ~1e-7 of the peak, bound 1e-5)."""
    from validation.references import BeamData, modal_reference

    ms, mu, ks, cs, kt, ct = 4000.0, 500.0, 4.0e5, 1.0e4, 1.6e6, 300.0
    truck = R.TruckModel(("body.bounce", "axle.bounce"), np.diag([ms, mu]),
                         ks * np.array([[1.0, -1.0], [-1.0, 1.0]]),
                         cs * np.array([[1.0, -1.0], [-1.0, 1.0]]), np.array([[0.0, 1.0]]),
                         np.array([kt]), np.array([ct]), np.array([0.0]), np.array([0.0]),
                         np.array([ms, mu]))
    v, L = 20.0, 25.0
    deck = R.sine_beam(L, 4.865e10, 18358.0, 6)
    ref = R.coupled_reference(deck, truck, v, 0.0, L / v)
    old = modal_reference(BeamData(L, 4.865e10, 18358.0), [ms, mu], [ks], [cs], kt, ct, v,
                          L / v, n_modes=6, max_step=2e-3)
    t = np.linspace(0.0, L / v, 300)
    u, u_old = ref.deflection(t, L / 2), old.deflection(t, L / 2)
    assert np.max(np.abs(u - u_old)) < 1e-5 * np.max(np.abs(u_old))
    z, z_old = ref.vehicle(t), old.vehicle(t)
    assert np.max(np.abs(z - z_old)) < 1e-5 * np.max(np.abs(z_old))
    P, P_old = ref.contact_force(t)[:, 0], old.contact_force(t)
    assert np.max(np.abs(P - P_old)) < 1e-5 * np.max(P_old)


def test_navier_plate_modes_closed_form_and_unit_modal_mass():
    a, b, D, rh = 25.0, 10.0, 7.0e7, 750.0
    deck = R.navier_plate(a, b, D, rh, 8)
    assert np.all(np.diff(deck.omega) >= 0)
    m, n = np.round(deck.kx * a / math.pi), np.round(deck.ky * b / math.pi)
    assert (m[0], n[0]) == (1, 1)
    np.testing.assert_allclose(deck.omega, math.pi**2 * ((m / a) ** 2 + (n / b) ** 2)
                               * math.sqrt(D / rh), rtol=1e-12)
    # orthonormality: rho h int phi_i phi_j dA = delta_ij (Gauss-Legendre, exact here)
    g, w = np.polynomial.legendre.leggauss(40)
    X, Y = np.meshgrid(0.5 * a * (g + 1), 0.5 * b * g)
    WW = np.outer(w, w) * 0.25 * a * b
    phi = deck.shapes(X.ravel(), Y.ravel())
    gram = rh * (phi * WW.ravel()) @ phi.T
    np.testing.assert_allclose(gram, np.eye(8), atol=1e-10)


def test_rayleigh_ratios_hit_the_targets():
    om = R.sine_beam(25.0, 4.865e10, 18358.0, 5).omega
    z = R.rayleigh_ratios(om, 0.02)
    assert z[0] == pytest.approx(0.02) and z[1] == pytest.approx(0.02)
    assert z[4] > 0.02  # the stiffness term grows with frequency


def _periodic_road(period: float, seed: int = 3):
    """Class C periodic tracks at the H20-44 wheel paths with the Bessel coherence."""
    psd = rs.ISO8608("C")
    return R.harmonic_road(psd, psd.n_min, psd.n_max, period, [-0.915, 0.915],
                           R.bessel_coherence, seed)


def test_frf_steady_state_matches_state_space_time_integration():
    """Steady state by the FRF (with the images of the linear road reading) vs the
    state-space integration (scipy.signal.lsim, first-order hold) on the same periodic
    two-track road, run-in of 9 s excluded (transient exp(-1.59 x 9) = 6e-7 of the
    initial one). lsim converges at O(dt^2): its error at v dt = dx/8 is bounded by
    2 x 4/3 |ratio(dx/4) - ratio(dx/8)| (Richardson) + 2e-6 (transient)."""
    period, dx, v, t_a = 25.6, 0.02, 20.0, 9.0
    road = _periodic_road(period)
    truck = R.truck_model("h20_44")
    x = np.arange(0.0, t_a * v + 2 * period + dx / 2, dx)
    z = road.heights(x)
    lines = [z[0 if y < 0 else 1] for y in truck.y]
    t_end = t_a + period / v
    ratios = {}
    for k in (4, 8):
        out = R.rigid_road_response(truck, v, x, lines, dx / (k * v), t_end)
        sel = (out["t"] >= t_a - 1e-9) & (out["t"] < t_end - 1e-9)
        ss = R.steady_state(truck, road, v, out["t"][sel], sampled_dx=dx)
        ratios[k] = np.concatenate([
            np.sqrt(np.mean(out[key][sel] ** 2, axis=0) / np.mean(ss[key] ** 2, axis=0))
            for key in ("acc", "force")])
    tol = 2 * 4 / 3 * np.abs(ratios[4] - ratios[8]) + 2e-6
    assert np.all(np.abs(ratios[8] - 1) <= tol)
    assert np.all(np.abs(ratios[8] - 1) < 1e-4)


def test_spectral_variances_symmetry_limits():
    """Identical tracks (coherence 1) excite no roll; the roll response grows as the
    coherence falls (independent tracks: most roll)."""
    psd = rs.ISO8608("C")
    truck = R.truck_model("h20_44")
    iroll = truck.index("body.roll")
    args = (psd, psd.n_min, psd.n_max)
    same = R.spectral_variances(truck, 20.0, psd, lambda n, b: np.ones_like(n), *args[1:],
                                n_points=801)
    iso = R.spectral_variances(truck, 20.0, psd, R.bessel_coherence, *args[1:], n_points=801)
    ind = R.spectral_variances(truck, 20.0, psd, lambda n, b: np.zeros_like(n), *args[1:],
                               n_points=801)
    bounce = truck.index("body.bounce")
    # The coherent roll density sum_ww' h_w G_ww' conj(h_w') cancels: left and right
    # wheels' roll responses are opposite. What is left is round-off of its ingredients:
    # the nw^2 terms (a sum of nw^2 products, <= nw^2 eps of sum |h_w G h_w'|) and the FRF
    # solve, whose left/right antisymmetry holds to <= cond(dyn) eps per h (two of them);
    # sum_ww' |h_w| |h_w'| Gd <= nw sum_w |h_w|^2 Gd, the independent-track density.
    # (Measured: 1.2e-18 with OpenBLAS Haswell kernels, 0 with Sandybridge, < 5.5e-21 on
    # the AVX-512 machine; bound 1.2e-13, while a broken symmetry gives O(ind) = 0.39.)
    nw = truck.kt.size
    n = np.exp(np.linspace(math.log(psd.n_min), math.log(psd.n_max), 801))
    om = 2 * math.pi * 20.0 * n
    dyn = (truck.K_total[None] - om[:, None, None] ** 2 * truck.M[None]
           + 1j * om[:, None, None] * truck.C_total[None])
    cond = float(np.max(np.linalg.cond(dyn)))
    roundoff = (nw**2 + 2 * cond) * np.finfo(float).eps * nw * ind["acc"][iroll]
    assert same["acc"][iroll] <= roundoff
    assert 0 < iso["acc"][iroll] < ind["acc"][iroll]
    # bounce sums the two tracks: coherent tracks give more bounce than independent ones
    assert same["acc"][bounce] > iso["acc"][bounce] > ind["acc"][bounce]


def test_coupled_fem_on_a_periodic_rigid_road_matches_the_frf():
    """Small version of case ref-rigid-road-spectral (a): the 3D truck on coupled-fem on
    the SAME periodic road, before the deck, vs the FRF steady state; the rms ratios are
    within 2 x the Richardson estimate of the O(dt^2) error + 1e-4, and within 1 %. The
    road samples (5 mm) are much finer than v dt, so what the integrator reads between
    its steps is a smooth O((v dt)^2) approximation (Richardson applies)."""
    period, dx, v, t_a = 25.6, 0.005, 20.0, 6.0
    road = _periodic_road(period)
    truck = R.truck_model("h20_44")
    ap = v * t_a + period + 10.0
    x = np.arange(0.0, ap + 20.0 + dx / 2, dx)
    tracks = types.SimpleNamespace(x=x, y=road.y, z=road.heights(x))
    br = vbi.bridges.beam(spans=[10.0], n_elements=10)
    ratios = {}
    for dt in (2e-3, 1e-3):
        sc = vbi.Scenario(bridge=br, vehicle=vbi.vehicles.h20_44(), speed=v, road=tracks,
                          approach=ap, dt=dt, retained_modes=1)
        r = vbi.simulate(sc, backend="coupled-fem", penalty=None)
        sel = (r.t >= t_a - 1e-9) & (r.t < t_a + period / v - 1e-9)
        assert r.wheel_x[sel].max() < ap
        ss = R.steady_state(truck, road, v, r.t[sel], sampled_dx=dx)
        f_b = r.contact_force[sel] - r.static_wheel_load
        ratios[dt] = np.concatenate([
            np.sqrt(np.mean(r.vehicle_acceleration[sel] ** 2, axis=0)
                    / np.mean(ss["acc"] ** 2, axis=0)),
            np.sqrt(np.mean(f_b**2, axis=0) / np.mean(ss["force"] ** 2, axis=0))])
    err = np.abs(ratios[1e-3] - 1)
    assert np.all(err <= 2 * 4 / 3 * np.abs(ratios[2e-3] - ratios[1e-3]) + 1e-4)
    assert np.all(err < 0.01)


def test_planar_backend_matches_the_pitch_plane_reference_on_an_iso_road():
    """Small version of case ref-planar-iso-beam: planar on a class C profile over the
    25 m beam vs the own modal reference; the error of the default step is within 2 x its
    Richardson estimate + the reference's truncation (5 vs 8 modes) + 1e-5 (the
    reference at rtol 1e-8 is accurate to ~1e-7 of the peak)."""
    from validation.cases_refs import BEAM_EI, BEAM_L, BEAM_M, axle_forces, beam_deck

    v, ap = 30.0, 5.0
    br = vbi.bridges.beam(spans=[BEAM_L], EI=BEAM_EI, mass_per_length=BEAM_M, n_elements=50,
                          damping=0.02)
    prof = rs.profile(rs.ISO8608("C"), length=60.0, dx=0.05, seed=11)
    truck = R.truck_model("h20_44", planar=True)
    sc = vbi.Scenario(bridge=br, vehicle=vbi.vehicles.h20_44(), speed=v, road=prof,
                      approach=ap)
    dt0 = sc.time_step()[0]
    r1 = vbi.simulate(sc, backend="planar")
    import dataclasses

    r2 = vbi.simulate(dataclasses.replace(sc, dt=dt0 / 2), backend="planar")
    refs = {nm: R.coupled_reference(beam_deck(nm), truck, v, ap, float(r1.t[-1]), prof.x,
                                    [prof.z] * 4, rtol=1e-8) for nm in (5, 8)}
    u = refs[8].deflection(r1.t, BEAM_L / 2)
    scale = np.max(np.abs(u))
    trunc = np.max(np.abs(refs[5].deflection(r1.t, BEAM_L / 2) - u)) / scale
    rich = 4 / 3 * np.max(np.abs(r1.displacement[:, 0] - r2.displacement[::2, 0])) / scale
    err = np.max(np.abs(r1.displacement[:, 0] - u)) / scale
    assert err <= 2 * rich + trunc + 1e-5
    P = refs[8].contact_force(r1.t[::8])
    Pa = np.stack([P[:, :2].sum(axis=1), P[:, 2:].sum(axis=1)], axis=1)
    P0 = np.array([2 * 18246.6, 2 * 72986.4])
    eP = np.max(np.abs(axle_forces(r1)[::8] - Pa)) / np.max(np.abs(Pa - P0))
    assert eP < 1e-3


@pytest.mark.slow
@pytest.mark.parametrize("cid", ["ref-planar-iso-beam", "ref-navier-plate",
                                 "ref-rigid-road-spectral"])
def test_reference_cases_pass_in_quick_mode(tmp_path, cid):
    from validation import cases_refs  # noqa: F401 (registers the cases)
    from validation import harness as H

    c = next(c for c in H.CASES if c.id == cid)
    res = H.run_case(c, H.Context(quick=True, figures=tmp_path))
    assert res.status == "pass", (res.reason, res.outcome and res.outcome.tables)


def test_tests_import_only_public_names_of_validation():
    """Tests use the public reference modules (validation/references*.py, harness.py), never
    an underscore module or name of validation/."""
    import ast

    bad = []
    for path in sorted(Path(__file__).parent.glob("test_*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("validation"):
                names = [*node.module.split("."), *(a.name for a in node.names)]
            elif isinstance(node, ast.Import):
                names = [p for a in node.names if a.name.startswith("validation")
                         for p in a.name.split(".")]
            elif (isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "importorskip"
                  and node.args and isinstance(node.args[0], ast.Constant)
                  and str(node.args[0].value).startswith("validation")):
                names = str(node.args[0].value).split(".")
            else:
                continue
            bad += [f"{path.name}:{node.lineno} {n}" for n in names if n.startswith("_")]
    assert not bad, bad
