"""Independent references for the truck on real roads: pitch-plane H20-44 on an ISO road
over a beam, the 3D truck on a Navier plate, the stationary rigid-road response by
the frequency-domain method.

Every reference is computed in :mod:`validation.references_truck` from the physical data
(the vehicle's TOML data, beam and plate properties), never through the backends.
"""

from __future__ import annotations

import math

import numpy as np

from .harness import Context, NotRun, Outcome, case, md_table, require
from .references_truck import (
    bessel_coherence,
    coupled_reference,
    harmonic_road,
    navier_plate,
    rayleigh_ratios,
    rigid_road_response,
    sine_beam,
    spectral_variances,
    steady_state,
    truck_model,
)

#: the project's 25 m beam (50 elements), 2 % Rayleigh damping at modes 1 and 2
BEAM_L, BEAM_EI, BEAM_M, BEAM_ZETA = 25.0, 4.865e10, 18358.0, 0.02
ROAD_SEED = 20130801


def _vbi():
    be = require("vbi_backends.backends")
    sc = require("vbi_backends.scenario")
    veh = require("vbi_backends.vehicles")
    return be, sc, veh


def midspan_influence(a: np.ndarray, L: float, EI: float) -> np.ndarray:
    """Midspan deflection (m, down +) of a simply supported beam under a unit load at ``a``
    (m): ``a (3 L^2 - 4 a^2) / (48 EI)`` for ``a <= L/2``, symmetric; zero off the span."""
    a = np.asarray(a, dtype=float)
    s = np.where(a <= L / 2, a, L - a)
    return np.where((a >= 0) & (a <= L), s * (3 * L**2 - 4 * s**2) / (48 * EI), 0.0)


def vertical_truck(planar):
    """The vertical-only model of a two-axle pitch-plane truck, built from the planar
    model's data: the body's mass split over the axles by the lever rule (its static
    suspension loads), each share a sprung mass on its axle's suspension (the rule
    ``Vehicle.vertical`` documents), as a TruckModel with DOFs (share_f, share_r, axle_f,
    axle_r)."""
    from .references_truck import TruckModel

    ib, ip = planar.index("body.bounce"), planar.index("body.pitch")
    iff, ir = planar.index("front_axle.bounce"), planar.index("rear_axle.bounce")
    m_b = planar.M[ib, ib]
    # body CoM from the pitch lever arms of the suspension rows: K[ib, ip] = sum k (x - xb)
    xf, xr = 0.0, float(planar.x.min())
    kf, kr = -planar.K[ib, iff], -planar.K[ib, ir]
    cf, cr = -planar.C[ib, iff], -planar.C[ib, ir]
    # the lever arm of the front spring about the CoM: K[ip, iff] / K[ib, iff] = xf - xb
    xb = xf - planar.K[ip, iff] / planar.K[ib, iff]
    share_f = m_b * (xb - xr) / (xf - xr)
    M = np.diag([share_f, m_b - share_f, planar.M[iff, iff], planar.M[ir, ir]])
    K = np.zeros((4, 4))
    C = np.zeros((4, 4))
    for (i, j), k, c in (((0, 2), kf, cf), ((1, 3), kr, cr)):
        g = np.zeros(4)
        g[i], g[j] = 1.0, -1.0
        K += k * np.outer(g, g)
        C += c * np.outer(g, g)
    wrow = np.zeros((planar.kt.size, 4))
    wrow[planar.x == xf, 2] = 1.0
    wrow[planar.x == xr, 3] = 1.0
    return TruckModel(("share_f.bounce", "share_r.bounce", "front_axle.bounce",
                       "rear_axle.bounce"), M, K, C, wrow, planar.kt, planar.ct, planar.x,
                      planar.y, np.diag(M).copy())


def _axle_sum(P: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Contact forces of the tyres (nt, n_tyres) summed per axle (front first)."""
    xs = sorted(set(x.tolist()), reverse=True)
    return np.stack([P[:, x == xa].sum(axis=1) for xa in xs], axis=1)


def beam_deck(n_modes: int):
    deck = sine_beam(BEAM_L, BEAM_EI, BEAM_M, n_modes)
    return deck.with_damping(rayleigh_ratios(deck.omega, BEAM_ZETA))


def _quasi_static(truck, v: float, ap: float, t: np.ndarray) -> np.ndarray:
    """Closed-form quasi-static midspan deflection (m, up +) of the static axle loads."""
    P0 = _axle_sum(truck.static_loads()[None, :], truck.x)[0]
    x_front = truck.x.max() - truck.x.min()       # road x at t = 0 (rear wheel at 0)
    return -sum(P0[i] * midspan_influence(x0 + v * t - ap, BEAM_L, BEAM_EI)
                for i, x0 in enumerate((x_front, 0.0)))


def axle_forces(r) -> np.ndarray:
    """A Result's contact forces summed per axle (front first)."""
    return _axle_sum(r.contact_force, r.wheel_x[0] - r.wheel_x[0].max())


def _beam_errors(r, ref, truck, v: float, ap: float) -> tuple[float, float, float]:
    """(deflection error, axle-force error, DAF) of a backend Result against a reference."""
    u = ref.deflection(r.t, BEAM_L / 2)
    eu = float(np.max(np.abs(r.displacement[:, 0] - u)) / np.max(np.abs(u)))
    P0 = _axle_sum(truck.static_loads()[None, :], truck.x)[0]
    Pr = _axle_sum(ref.contact_force(r.t[::4]), truck.x)
    eP = float(np.max(np.abs(axle_forces(r)[::4] - Pr)) / np.max(np.abs(Pr - P0)))
    daf = float(np.max(-r.displacement[:, 0]) / np.max(-_quasi_static(truck, v, ap, r.t)))
    return eu, eP, daf


def _self_differences(res: dict, scale_u: float, P0: np.ndarray) -> tuple[list, list]:
    """``|y_dt - y_dt/2|`` and ``|y_dt/2 - y_dt/4|`` (relative) of deflection and forces."""
    du, dP = [], []
    for ka, kb in ((1, 2), (2, 4)):
        ra, rb = res[ka], res[kb]
        n = min(ra.t.size, rb.t[::2].size)      # the runs may end one step apart
        if not np.allclose(ra.t[:n], rb.t[::2][:n], rtol=0, atol=1e-9):
            raise RuntimeError("the dt and dt/2 runs have no common time grid")
        du.append(float(np.max(np.abs(ra.displacement[:n, 0] - rb.displacement[::2][:n, 0]))
                        / scale_u))
        Pa, Pb = axle_forces(ra)[:n], axle_forces(rb)[::2][:n]
        dP.append(float(np.max(np.abs(Pa - Pb)) / np.max(np.abs(Pa - P0))))
    return du, dP


def _planar_speed(ctx: Context, v: float, br, prof, axs) -> tuple[list, list, str, float]:
    """Case ``ref-planar-iso-beam`` at one speed: table rows, convergence row, note and
    the worst error / tolerance."""
    be, scm, veh = _vbi()
    truck = truck_model("h20_44", planar=True)
    n_modes = (8, 12) if ctx.quick else (10, 20)
    sc = scm.Scenario(bridge=br, vehicle=veh.h20_44(), speed=v, road=prof,
                      approach=10.0 if ctx.quick else None)
    ap, dt0 = float(sc.approach), sc.time_step()[0]
    res = {k: be.simulate(scm.Scenario(bridge=br, vehicle=veh.h20_44(), speed=v, road=prof,
                                       approach=ap, dt=dt0 / k), backend="planar")
           for k in (1, 2, 4)}
    t_end = float(res[1].t[-1])
    refs = {nm: coupled_reference(beam_deck(nm), truck, v, ap, t_end, prof.x,
                                  [prof.z] * truck.kt.size) for nm in n_modes}
    ref = refs[n_modes[-1]]
    tt = np.linspace(0.0, t_end, 4001)
    u_ref = ref.deflection(tt, BEAM_L / 2)
    daf_ref = float(np.max(-u_ref) / np.max(-_quasi_static(truck, v, ap, tt)))
    P_ref = _axle_sum(ref.contact_force(res[1].t), truck.x)
    if np.any(P_ref <= 0):
        raise RuntimeError("lift-off in the reference: the case is mis-set")
    P0 = _axle_sum(truck.static_loads()[None, :], truck.x)[0]
    trunc = float(np.max(np.abs(refs[n_modes[0]].deflection(tt, BEAM_L / 2) - u_ref))
                  / np.max(np.abs(u_ref)))
    errs = {k: _beam_errors(r, ref, truck, v, ap) for k, r in res.items()}
    du, dP = _self_differences(res, float(np.max(np.abs(u_ref))), P0)
    p_u, p_P = math.log2(du[0] / du[1]), math.log2(dP[0] / dP[1])
    # Newmark's error of the default step by Richardson (4/3 |y_dt - y_dt/2|) times 2, plus
    # the reference's modal truncation and 1e-5
    tol_u = 2 * 4 / 3 * du[0] + trunc + 1e-5
    tol_P = 2 * 4 / 3 * dP[0] + trunc + 1e-5
    eu, eP, daf = errs[1]
    # the DAF from the deflection over the closed-form quasi-static one, and the backend's
    # own metric Result.daf() (its quasi-static pass from the FE influence lines, exact at
    # the nodes for Hermite elements)
    daf_metric = float(res[1].daf())
    e_daf = max(abs(daf - daf_ref), abs(daf_metric - daf_ref))
    tol_daf = daf_ref * tol_u
    # convergence: the self-differences must shrink at least like dt (order >= 1); the
    # estimates scatter about 2 (1.5-3.2 measured) because the road's kinks (every 5 cm)
    # fall at varying positions within the steps
    ok_order = p_u >= 1.0 and p_P >= 1.0
    worst = max(eu / tol_u, eP / tol_P, e_daf / tol_daf, 0.0 if ok_order else 10.0)
    ok = eu <= tol_u and eP <= tol_P and e_daf <= tol_daf and ok_order
    rows = [[v, "planar", eu, tol_u, eP, tol_P,
             f"{daf:.5f} / {daf_metric:.5f} ({daf_ref:.5f})", "pass" if ok else "FAIL"]]
    dts = [res[k].dt for k in (1, 2, 4)]
    conv = [v, *(f"{dts[i]:.2e}: {errs[k][0]:.2e} / {errs[k][1]:.2e}"
                 for i, k in enumerate((1, 2, 4))), f"{p_u:.2f} / {p_P:.2f}"]
    for name, model in (("coupled-fem", None), ("vertical", vertical_truck(truck))):
        if name not in be.backends():
            rows.append([v, name, "-", "-", "-", "-", "-", "not run: not registered"])
            continue
        r = be.simulate(scm.Scenario(bridge=br, vehicle=veh.h20_44(), speed=v, road=prof,
                                     approach=ap), backend=name,
                        **({"penalty": None} if name == "coupled-fem" else {}))
        # coupled-fem: the 3D truck on one profile has no roll, the pitch-plane reference
        # applies; vertical: its own lever-rule quarter cars
        tm = ref if model is None else coupled_reference(
            beam_deck(n_modes[0]), model, v, ap, float(r.t[-1]), prof.x,
            [prof.z] * model.kt.size)
        e = _beam_errors(r, tm, model or truck, v, ap)
        te = (2.5 * tol_u, 2.5 * tol_P)
        worst = max(worst, e[0] / te[0], e[1] / te[1])
        rows.append([v, name, e[0], te[0], e[1], te[1], f"{e[2]:.5f}",
                     "pass" if e[0] <= te[0] and e[1] <= te[1] else "FAIL"])
    if axs is not None:
        _plot_planar(axs, v, res, tt, u_ref, _quasi_static(truck, v, ap, tt), P_ref, dts,
                     errs, (du, dP))
    note = (f"v = {v:g} m/s: approach {ap:.1f} m, reference steps {ref.n_steps}, modal "
            f"truncation ({n_modes[0]} vs {n_modes[1]} modes) {trunc:.1e}; self-differences "
            f"|y_dt - y_dt/2|, |y_dt/2 - y_dt/4|: deflection {du[0]:.2e}, {du[1]:.2e}; axle "
            f"forces {dP[0]:.2e}, {dP[1]:.2e}")
    return rows, conv, note, worst


def _plot_planar(axs, v, res, tt, u_ref, u_qs, P_ref, dts, errs, diffs) -> None:
    t = res[1].t
    axs[0].plot(t, 1e3 * res[1].displacement[:, 0], lw=2, alpha=0.6,
                label=f"planar, v = {v:g} m/s")
    axs[0].plot(tt, 1e3 * u_ref, "k--", lw=0.8, label="reference")
    axs[0].plot(tt, 1e3 * u_qs, "k:", lw=0.8, label="quasi-static")
    Pb = axle_forces(res[1])
    for i, lab in enumerate(("front", "rear")):
        axs[1].plot(t, Pb[:, i] / 1e3, lw=2, alpha=0.6, label=f"planar {lab} axle")
        axs[1].plot(t, P_ref[:, i] / 1e3, "k--", lw=0.6)
    axs[2].loglog(dts, [errs[k][0] for k in (1, 2, 4)], "o-", label="deflection vs ref.")
    axs[2].loglog(dts, [errs[k][1] for k in (1, 2, 4)], "s-", label="axle forces vs ref.")
    axs[2].loglog(dts[:2], diffs[0], "o--", label="deflection |y_dt - y_dt/2|")
    axs[2].loglog(dts[:2], diffs[1], "s--", label="forces |y_dt - y_dt/2|")
    axs[2].loglog(dts, errs[1][0] * (np.array(dts) / dts[0]) ** 2, "k:", lw=0.8,
                  label="order 2")
    for ax, yl in zip(axs, ("midspan deflection, mm", "axle force, kN (dashed: ref.)",
                            "relative error")):
        ax.set_xlabel("dt, s" if ax is axs[2] else "t, s")
        ax.set_ylabel(yl)
        ax.legend(fontsize=7)


@case("ref-planar-iso-beam", "Independent references",
      "Pitch-plane H20-44 on an ISO road over a 25 m beam",
      "H20-44 (pitch-plane: body bounce + pitch, axle hops) on an ISO 8608 class C profile "
      "over the 25 m simply supported beam (50 elements, 2 % Rayleigh damping): midspan "
      "deflection history, DAF and axle contact forces of `planar` (dt, dt/2, dt/4), "
      "`vertical` and `coupled-fem` on the same realised profile",
      "own modal beam (sine modes, the same Rayleigh ratios per mode) coupled to the "
      "pitch-plane truck built from the H20-44 data, DOP853 rtol 1e-9 "
      "(validation/references_truck.py); vertical: the lever-rule quarter cars from the "
      "same data")
def planar_iso_beam(ctx: Context) -> Outcome:
    import matplotlib.pyplot as plt

    be = require("vbi_backends.backends")
    rs = require("roadsurf")
    beam = require("vbi_backends.bridges", "beam")
    if "planar" not in be.backends():
        raise NotRun("backend 'planar' not registered")
    br = beam(spans=[BEAM_L], EI=BEAM_EI, mass_per_length=BEAM_M, n_elements=50,
              damping=BEAM_ZETA)
    speeds = (20.0,) if ctx.quick else (12.0, 30.0)
    prof = rs.profile(rs.ISO8608("C"), length=210.0 if ctx.quick else 400.0, dx=0.05,
                      seed=ROAD_SEED)
    rows, conv_rows, notes, worst = [], [], [], 0.0
    fig, axs = plt.subplots(1, 3, figsize=(13, 3.3))
    for v in speeds:
        r, c, n, w = _planar_speed(ctx, v, br, prof, axs if v == speeds[-1] else None)
        rows += r
        conv_rows.append(c)
        notes.append(n)
        worst = max(worst, w)
    fname = ctx.savefig(fig, "ref_planar_iso_beam")
    return Outcome(
        error=worst, tolerance=1.0,
        error_label="max over speeds, backends and quantities of error / tolerance "
        "(deflection: max |u - u_ref| / max |u_ref|; axle forces: max |P - P_ref| / max "
        "|P_ref - P0|; DAF: |DAF - DAF_ref|), 10 if an observed order is below 1",
        tolerance_source="Newmark's O(dt^2) error of the default step by Richardson "
        "extrapolation (4/3 |y_dt - y_dt/2|) times 2, plus the reference's modal "
        "truncation (8 vs 12 modes quick, 10 vs 20 full) and 1e-5; DAF: DAF_ref x the "
        "deflection tolerance; the other backends 2.5 x planar's (same step rule); observed "
        "order of planar (log2 of the ratio of the self-differences of the dt, dt/2, dt/4 "
        "runs) >= 1: 2 asymptotically, scattered (1.5-3.2 measured) by the road's kinks "
        "at varying positions within the steps",
        figure=fname,
        notes=[*notes,
               "coupled-fem runs the 3D truck with exact contact (penalty=None); on one "
               "profile its roll is not excited, so the pitch-plane reference applies; "
               "vertical is checked against its own lever-rule quarter-car reference",
               "DAF: max midspan deflection over the closed-form quasi-static deflection of "
               "the static axle loads; for planar also the backend's Result.daf() (after "
               "the slash); the reference's value in brackets"],
        tables=[md_table(["v (m/s)", "backend", "deflection", "tol", "axle forces", "tol",
                          "DAF (ref)", "verdict"], rows),
                md_table(["v (m/s)", "dt: defl. / force errors", "dt/2", "dt/4",
                          "observed order (defl. / force, self-differences)"], conv_rows)])


# ---- stationary rigid-road response of the 3D truck: frequency domain -------------------
#: wheel tracks of the H20-44 at lane offset 0, m
TRACKS_Y = (-0.915, 0.915)
RIGID_QUANTITIES = ("body.bounce", "body.pitch", "body.roll")


def _rms(a: np.ndarray) -> np.ndarray:
    return np.sqrt(np.mean(a**2, axis=0))


def _deterministic_rigid(ctx: Context, truck, psd, v: float) -> tuple[list, float, dict]:
    """Part (a): a backend on the SAME periodic two-track road as the FRF steady state."""
    import types

    be, scm, veh = _vbi()
    beam = require("vbi_backends.bridges", "beam")
    # window after 2 settling times (1e-4); samples (5 mm) much finer than v dt, so what
    # the integrator reads between steps is a smooth O((v dt)^2) approximation
    period, dx, t_a = 102.4, 0.005, 6.0
    road = harmonic_road(psd, psd.n_min, psd.n_max, period, TRACKS_Y, bessel_coherence,
                         ROAD_SEED)
    ap = v * t_a + period + 10.0                 # the deck (10 m beam) after the window
    x = np.arange(0.0, ap + 20.0 + dx / 2, dx)
    tracks = types.SimpleNamespace(x=x, y=road.y, z=road.heights(x))
    br = beam(spans=[10.0], n_elements=10)
    rows, worst, out = [], 0.0, {}
    names = [b for b in (("coupled-fem",) if ctx.quick else ("coupled-fem", "modal"))
             if b in be.backends()]
    if not names:
        raise NotRun("no 3D-vehicle backend (coupled-fem, modal) registered")
    for name in names:
        ratios = {}
        for dt in (1e-3, 5e-4):
            sc = scm.Scenario(bridge=br, vehicle=veh.h20_44(), speed=v, road=tracks,
                              approach=ap, dt=dt, retained_modes=1)
            r = be.simulate(sc, backend=name, penalty=None)
            sel = (r.t >= t_a - 1e-9) & (r.t < t_a + period / v - 1e-9)
            if r.wheel_x[sel].max() >= ap:
                raise RuntimeError("the analysis window reaches the deck: case mis-set")
            ref = steady_state(truck, road, v, r.t[sel], sampled_dx=dx)
            idx = [r.vehicle_dofs.index(f"0:{q}") for q in RIGID_QUANTITIES]
            ia = [truck.index(q) for q in RIGID_QUANTITIES]
            ratios[dt] = np.concatenate([
                _rms(r.vehicle_acceleration[sel][:, idx]) / _rms(ref["acc"][:, ia]),
                _rms(r.contact_force[sel] - r.static_wheel_load) / _rms(ref["force"])])
            out[(name, dt)] = (r.t[sel], r.vehicle_acceleration[sel][:, idx[0]],
                               ref["acc"][:, ia[0]])
        e1, e2 = np.abs(ratios[1e-3] - 1), np.abs(ratios[5e-4] - 1)
        # Richardson: the O(dt^2) error of the dt = 1e-3 run is 4/3 |y_dt - y_dt/2|, x 2,
        # + 1e-4 (the images |m| > 2 of the linear road reading, the transient)
        tol = 2 * 4 / 3 * np.abs(ratios[1e-3] - ratios[5e-4]) + 1e-4
        worst = max(worst, float(np.max(e1 / tol)), float(np.max(e1)) / 0.01)
        rows.append([name, "1e-3", *(f"{x:.5f}" for x in ratios[1e-3]),
                     "pass" if np.all(e1 <= tol) and np.all(e1 <= 0.01) else "FAIL"])
        rows.append([name, "5e-4", *(f"{x:.5f}" for x in ratios[5e-4]),
                     f"order {math.log2(float(np.max(e1) / np.max(e2))):.2f}"])
    return rows, worst, out


def _statistical_rigid(ctx: Context, truck, psd, v: float) -> tuple[list, float, str]:
    """Part (b): the toolkit's isotropic tracks through the truck (own time-domain
    solution), ensemble mean square vs the spectral integral with the Bessel coherence."""
    rs = require("roadsurf")
    n_samples, length, dx = ctx.n(8, 48), ctx.n(1000, 2000), 0.05
    t_a = 6.0
    sv = spectral_variances(truck, v, psd, bessel_coherence, psd.n_min, psd.n_max,
                            n_points=4001, sampled_dx=dx)
    ia = [truck.index(q) for q in RIGID_QUANTITIES]
    theory = np.concatenate([sv["acc"][ia], sv["force"]])
    ms = []
    for child in np.random.SeedSequence(ROAD_SEED).spawn(n_samples):
        tr = rs.tracks(psd, list(TRACKS_Y), length=length, dx=dx, coherence="isotropic",
                       seed=child)
        lines = [tr.z[0 if y < 0 else 1] for y in truck.y]
        out = rigid_road_response(truck, v, tr.x, lines, dx / (4 * v), (length - 5.0) / v)
        sel = out["t"] >= t_a
        ms.append(np.concatenate([np.mean(out["acc"][sel][:, ia] ** 2, axis=0),
                                  np.mean(out["force"][sel] ** 2, axis=0)]))
    ms = np.array(ms)
    ratio = np.sqrt(ms.mean(axis=0) / theory)
    # SE of the rms ratio from the ensemble spread of the mean squares (delta method)
    se = 0.5 * ms.std(axis=0, ddof=1) / math.sqrt(n_samples) / ms.mean(axis=0)
    k = 3.5
    z = np.abs(ratio - 1) / se
    rows = [["ensemble rms / spectral rms", *(f"{x:.4f}" for x in ratio),
             "pass" if np.all(z <= k) else "FAIL"],
            ["standard error", *(f"{x:.4f}" for x in se), f"|z| max {z.max():.2f}"]]
    note = (f"(b): {n_samples} roads of {length:g} m (rs.tracks, ISO class C, isotropic "
            f"coherence, dx {dx:g} m, SeedSequence({ROAD_SEED}).spawn), the first {t_a:g} s "
            "excluded (run-in: 2 settling times of the slowest mode); theory: Gd sinc^4(n dx) "
            "(the linear reading of the samples) with the closed-form coherence x K1(x), "
            "x = 2 pi n b; the check |ratio - 1| <= 3.5 SE per quantity")
    return rows, float(z.max()) / k, note


@case("ref-rigid-road-spectral", "Independent references",
      "Stationary rigid-road response of the 3D truck by the frequency-domain method",
      "H20-44 (3D) at 20 m/s on two coherent ISO class C wheel tracks (b = 1.83 m): rms of "
      "body bounce / pitch / roll accelerations and of the 4 dynamic tyre forces; (a) a "
      "backend on the SAME periodic road (102.4 m period, coherent harmonic tracks) before "
      "the deck, run-in excluded, vs the FRF steady state; (b) the toolkit's isotropic "
      "tracks through the truck, ensemble vs the spectral integral",
      "own FRF H(w) = (K - w^2 M + i w C)^-1 W^T (kt + i w ct) from the H20-44 data, the 2x2 "
      "road spectral matrix Gd [1, x K1(x); x K1(x), 1] with the axle time delays "
      "(validation/references_truck.py); (b) own state-space time integration "
      "(scipy.signal.lsim)")
def rigid_road_spectral(ctx: Context) -> Outcome:
    import matplotlib.pyplot as plt

    rs = require("roadsurf")
    truck = truck_model("h20_44")
    psd = rs.ISO8608("C")
    v = 20.0
    rows_a, worst_a, hist = _deterministic_rigid(ctx, truck, psd, v)
    rows_b, worst_b, note_b = _statistical_rigid(ctx, truck, psd, v)
    fig, ax = plt.subplots(figsize=(7, 3.2))
    (t, a_b, a_r) = hist[("coupled-fem", 1e-3)] if ("coupled-fem", 1e-3) in hist else \
        next(iter(hist.values()))
    sel = t < t[0] + 3.0
    ax.plot(t[sel], a_b[sel], lw=2, alpha=0.6, label="backend, dt = 1e-3 s")
    ax.plot(t[sel], a_r[sel], "k--", lw=0.8, label="FRF steady state")
    ax.set_xlabel("t, s")
    ax.set_ylabel("body bounce acceleration, m/s^2")
    ax.legend(fontsize=7)
    fname = ctx.savefig(fig, "ref_rigid_road_spectral")
    cols = ["bounce acc.", "pitch acc.", "roll acc.", "FL force", "FR force", "RL force",
            "RR force"]
    return Outcome(
        error=max(worst_a, worst_b), tolerance=1.0,
        error_label="max of (a) |rms ratio - 1| / tol and / 0.01, (b) max |z| / 3.5, z = "
        "(ensemble rms ratio - 1) / SE",
        tolerance_source="(a) Newmark's O(dt^2) error of the dt = 1e-3 s run by Richardson "
        "(4/3 |ratio_dt - ratio_dt/2|) x 2 + 1e-4 (neglected images of the linear road "
        "reading, transient), and the issue's 1 %; (b) 3.5 standard errors of the ensemble rms "
        "(delta method on the spread of the per-road mean squares)",
        figure=fname,
        notes=["(a): rms over one road period (5.12 s) starting 6 s after the start (the "
               "transient of the slowest mode, decay rate 1.59 1/s, is down to 1e-4); the "
               "FRF includes sinc^2(n dx) of the backend's linear reading of the 0.005 m "
               "samples and its images; exact contact (penalty=None)", note_b],
        tables=[md_table(["backend", "dt (s)", *cols, "verdict"], rows_a),
                md_table(["(b)", *cols, "verdict"], rows_b)])


# ---- the 3D truck on a Navier plate -------------------------------------------------------
#: simply supported (four edges) concrete plate 25 m x 10 m x 0.3 m, 2 % Rayleigh damping
PLATE = {"a": 25.0, "b": 10.0, "t": 0.3, "E": 3.0e10, "nu": 0.2, "rho": 2500.0,
         "zeta": 0.02}
PLATE_LANE = 1.5          # eccentric lane (excites the torsional modes), m


def _navier_deck(n_modes: int):
    p = PLATE
    D = p["E"] * p["t"] ** 3 / (12 * (1 - p["nu"] ** 2))
    deck = navier_plate(p["a"], p["b"], D, p["rho"] * p["t"], n_modes)
    return deck.with_damping(rayleigh_ratios(deck.omega, p["zeta"]))


def _plate(mesh: tuple[int, int]):
    slab = require("vbi_backends.bridges", "slab")
    p = PLATE
    return slab(length=p["a"], width=p["b"], thickness=p["t"], E=p["E"], nu=p["nu"],
                density=p["rho"], mesh=mesh, supports="edges", damping=p["zeta"])


def _result_histories(r) -> dict[str, np.ndarray]:
    """Deflections at the output points, tyre forces and body bounce / pitch / roll of a
    Result, on its time grid."""
    idx = [r.vehicle_dofs.index(f"0:{n}") for n in RIGID_QUANTITIES]
    return {"u": r.displacement, "P": r.contact_force, "q": r.vehicle_displacement[:, idx]}


def _reference_histories(ref, r, truck) -> dict[str, np.ndarray]:
    """The same histories from a reference, at the Result's times and output points."""
    u = np.stack([ref.deflection(r.t, x, y) for x, y in zip(r.output_x, r.output_y)], 1)
    q = ref.vehicle(r.t)[:, [truck.index(n) for n in RIGID_QUANTITIES]]
    return {"u": u, "P": ref.contact_force(r.t), "q": q}


def _history_errors(h: dict, ref: dict, P0: np.ndarray) -> np.ndarray:
    """Relative errors: deflection (max over points of max |u - u_ref| / max |u_ref|),
    tyre forces (max |P - P_ref| / max |P_ref - P0|) and body bounce / pitch / roll
    (max |q - q_ref| / max |q_ref|); shape (5,)."""
    eu = np.max(np.abs(h["u"] - ref["u"]), axis=0) / np.max(np.abs(ref["u"]), axis=0)
    eP = np.max(np.abs(h["P"] - ref["P"])) / np.max(np.abs(ref["P"] - P0))
    eq = np.max(np.abs(h["q"] - ref["q"]), axis=0) / np.max(np.abs(ref["q"]), axis=0)
    return np.array([eu.max(), eP, *eq])


def _plate_road(ctx: Context, kind: str):
    """(road, approach): ``None`` and the vehicle length for the smooth road; ISO class C
    isotropic tracks at the wheel paths for ``"tracks"``."""
    rs = require("roadsurf")
    if kind == "smooth":
        return None, None
    ap = 5.0 if ctx.quick else 40.0
    tr = rs.tracks(rs.ISO8608("C"), [PLATE_LANE - 0.915, PLATE_LANE + 0.915],
                   length=ap + PLATE["a"] + 10.0, dx=0.05, coherence="isotropic",
                   seed=ROAD_SEED)
    return tr, ap


def replace_dt(sc, k: int):
    """The scenario with its default time step divided by ``k``."""
    import dataclasses

    return sc if k == 1 else dataclasses.replace(sc, dt=sc.time_step()[0] / k)


def _plate_runs(ctx: Context, kind: str, meshes) -> tuple[dict, dict, np.ndarray, object]:
    """Backend runs and their errors against the Navier reference on one road.

    Returns the errors per (backend, mesh), the dt-halved run's errors, the reference's
    truncation estimate and the finest coupled-fem Result with its reference (for the
    figure)."""
    be, scm, veh = _vbi()
    truck = truck_model("h20_44")
    road, ap = _plate_road(ctx, kind)
    lines = None if road is None else [road.z[0 if y < 0 else 1] for y in truck.y]
    n_modes = (30, 60) if ctx.quick else (60, 120)
    P0 = truck.static_loads()
    errs, refs = {}, {}
    for mesh in meshes:
        sc = scm.Scenario(bridge=_plate(mesh), vehicle=veh.h20_44(), speed=20.0,
                          lane_offset=PLATE_LANE, road=road, approach=ap,
                          output_points=[(PLATE["a"] / 2, 0.0), (PLATE["a"] / 2, PLATE_LANE)])
        runs = [("coupled-fem", 1)] + ([("coupled-fem", 2), ("modal", 1)]
                                       if mesh == meshes[-1] else [])
        for name, k in runs:
            r = be.simulate(replace_dt(sc, k), backend=name, penalty=None)
            if not refs:
                refs = {nm: coupled_reference(
                    _navier_deck(nm), truck, 20.0, float(sc.approach), float(r.t[-1]),
                    None if road is None else road.x, lines, lane_offset=PLATE_LANE)
                    for nm in n_modes}
                trunc = _history_errors(_reference_histories(refs[n_modes[0]], r, truck),
                                        _reference_histories(refs[n_modes[1]], r, truck), P0)
            ref_h = _reference_histories(refs[n_modes[1]], r, truck)
            errs[(name, mesh, k)] = _history_errors(_result_histories(r), ref_h, P0)
            if (name, k) == ("coupled-fem", 1):
                shown = (r, ref_h)
    return errs, trunc, shown


def _plate_case_rows(ctx: Context, kind: str, meshes, freq_err, ax) -> tuple[list, float]:
    """Table rows and the worst error / tolerance of the plate case on one road."""
    errs, trunc, (r, ref) = _plate_runs(ctx, kind, meshes)
    fine = errs[("coupled-fem", meshes[-1], 1)]
    # tolerance of the fine mesh: 2 x the FE frequency error of the first 6 modes (static
    # and dynamic deflection ~ 1 / omega^2) + the dt error (Richardson, dt vs dt/2) + the
    # reference's truncation + 1e-4
    dt_err = 4 / 3 * np.abs(fine - errs[("coupled-fem", meshes[-1], 2)])
    tol = 2 * freq_err[meshes[-1]] + dt_err + trunc + 1e-4
    # mesh convergence of the coupled response: halving h divides every error by >= 3
    # (order >= 1.6; MITC4 converges at O(h^2))
    ratio = errs[("coupled-fem", meshes[0], 1)] / fine
    rows, worst = [], float(np.max(3.0 / ratio))
    for (name, mesh, k), e in errs.items():
        if k != 1:
            continue
        if mesh == meshes[0]:
            verdict = (f"{'pass' if np.all(ratio >= 3.0) else 'FAIL'}: error / fine-mesh "
                       f"error {np.min(ratio):.1f}-{np.max(ratio):.1f}")
        else:
            t = (1.5 if name == "modal" else 1.0) * tol
            worst = max(worst, float(np.max(e / t)))
            verdict = "pass" if np.all(e <= t) else "FAIL"
        rows.append([kind, name, f"{mesh[0]} x {mesh[1]}", *e, verdict])
    rows.append([kind, "tolerance (fine mesh)", "", *tol, ""])
    ax.plot(r.t, 1e3 * r.displacement[:, 1], lw=2, alpha=0.6,
            label=f"coupled-fem {meshes[-1][0]}x{meshes[-1][1]}, {kind}")
    ax.plot(r.t, 1e3 * ref["u"][:, 1], "k--", lw=0.8)
    return rows, worst


@case("ref-navier-plate", "Independent references",
      "The 3D truck on a Navier plate (simply supported on four edges)",
      "H20-44 (3D, 7 DOF) at 20 m/s in an eccentric lane (1.5 m) over a 25 x 10 x 0.3 m "
      "concrete plate simply supported on its four edges (MITC4, 2 % Rayleigh damping), "
      "smooth road and two different ISO class C tracks (roll excited): deflection at the "
      "centre and under the lane, tyre forces, body bounce / pitch / roll of `coupled-fem` "
      "(two meshes) and `modal`",
      "own Navier double-sine modal series (closed-form modes and frequencies, 60 modes "
      "quick, 120 full, "
      "the same Rayleigh ratios) coupled to the 3D truck built from the H20-44 data, DOP853 "
      "rtol 1e-9 (validation/references_truck.py)")
def navier_plate_case(ctx: Context) -> Outcome:
    import matplotlib.pyplot as plt

    be = require("vbi_backends.backends")
    if "coupled-fem" not in be.backends():
        raise NotRun("backend 'coupled-fem' not registered")
    # two meshes where the discretisation error dominates: at 80 x 32 the FE error vs
    # Navier (0.07-0.3 %) is below the Reissner-Mindlin vs Kirchhoff difference (the
    # Richardson limit of 40 x 16 / 80 x 32 is 0.17-0.68 % below Navier for modes 1-6)
    meshes = [(20, 8), (40, 16)]
    nav = _navier_deck(12)
    f_nav = nav.omega / (2 * math.pi)
    freq_err, frows = {}, []
    for mesh in meshes:
        f_fe = _plate(mesh).eigen(6)[0]
        rel = np.abs(f_fe / f_nav[:6] - 1)
        freq_err[mesh] = float(rel.max())
        frows.append([f"{mesh[0]} x {mesh[1]}", *(f"{x:.2e}" for x in rel)])
    rows, worst = [], 0.0
    fig, ax = plt.subplots(figsize=(7, 3.2))
    for kind in ("smooth", "tracks"):
        r, w = _plate_case_rows(ctx, kind, meshes, freq_err, ax)
        rows += r
        worst = max(worst, w)
    ax.set_xlabel("t, s")
    ax.set_ylabel("deflection under the lane, mm")
    ax.set_title("dashed: Navier reference", fontsize=9)
    ax.legend(fontsize=7)
    fname = ctx.savefig(fig, "ref_navier_plate")
    mn = ", ".join(f"({m},{n})" for m, n in np.round(np.stack([nav.kx * PLATE["a"],
                                                               nav.ky * PLATE["b"]], 1)
                                                     / math.pi).astype(int)[:6])
    return Outcome(
        error=worst, tolerance=1.0,
        error_label="max of (fine-mesh error / tolerance, 1.5 x tolerance for modal) and "
        "(3 / coarse-to-fine error ratio)",
        tolerance_source="fine mesh: 2 x the FE plate's largest frequency error vs Navier "
        "over the first 6 modes (deflection ~ 1/omega^2) + Newmark's dt error (Richardson, "
        "dt vs dt/2) + the reference's truncation (30 vs 60 modes quick, 60 vs 120 full) + "
        "1e-4; mesh convergence: halving the element size divides every error by >= 3 "
        "(order >= 1.6, MITC4 is O(h^2))",
        figure=fname,
        notes=[f"Navier frequencies f1-f6 = {', '.join(f'{x:.3f}' for x in f_nav[:6])} Hz, "
               f"modes (m, n) = {mn}; the FE plate (MITC4, Reissner-Mindlin, t/b = 0.03) "
               "with 'edges' supports is the hard simple support of Navier's plate",
               "exact contact (penalty=None); modal with its defaults (20 modes, static "
               "correction)"],
        tables=[md_table(["mesh", *(f"f{j} error" for j in range(1, 7))], frows),
                md_table(["road", "backend", "mesh", "deflection", "tyre forces",
                          "body bounce", "body pitch", "body roll", "verdict"], rows)])
