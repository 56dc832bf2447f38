"""Verification cases for vehicle-bridge interaction (moving force, sprung mass, lift-off, dt)."""

from __future__ import annotations

import math

import numpy as np

from .harness import Context, NotRun, Outcome, case, md_table, require
from .references import (
    BeamData,
    continuous_beam_modes,
    fryba_moving_force,
    modal_reference,
    moving_force_modal,
)

BEAM = BeamData(25.0, 4.865e10, 18358.0)
ALL_BACKENDS = ("coupled-fem", "modal", "planar", "vertical")
#: Options giving exact (rigid) tyre-deck contact, like the reference; the default penalty
#: ("auto", kc = 1000 kt) softens the tyre by 0.1 %, reported separately.
EXACT_CONTACT = {"coupled-fem": {"penalty": None}, "modal": {"penalty": None}}


def _beam():
    beam = require("vbi_backends.bridges", "beam")
    return beam(spans=[BEAM.L], EI=BEAM.EI, mass_per_length=BEAM.m, n_elements=50)


def _vbi():
    be = require("vbi_backends.backends")
    sc = require("vbi_backends.scenario")
    veh = require("vbi_backends.vehicles")
    return be, sc, veh


def _phase_tol(f_hz: float, dt: float, duration: float) -> float:
    """Relative error bound from the Newmark period error (omega dt)^2 / 12 accumulated
    over ``f duration`` cycles (times 2), plus 1e-4 for modal truncation / FE error."""
    return 2.0 * 2 * math.pi * f_hz * duration * (2 * math.pi * f_hz * dt) ** 2 / 12 + 1e-4


@case("moving-force-fryba", "Vehicle-bridge interaction",
      "Moving constant force on a simply supported beam",
      "midspan deflection history of a 100 kN force at 10 and 35 m/s, 25 m beam (50 elements), "
      "on every beam backend",
      "Fryba's closed-form modal series (200 modes)")
def moving_force(ctx: Context) -> Outcome:
    import matplotlib.pyplot as plt

    be, scm, veh = _vbi()
    br = _beam()
    f1 = float(br.eigen(1)[0][0])
    rows, worst = [], 0.0
    fig, ax = plt.subplots(figsize=(6, 3.2))
    names = [b for b in be.backends() if b in ("planar", "vertical", "modal", "coupled-fem")]
    for v in (10.0, 35.0):
        for name in names:
            sc = scm.Scenario(bridge=br, vehicle=veh.moving_force(1.0e5), speed=v)
            try:
                r = be.simulate(sc, backend=name)
            except ValueError as exc:
                rows.append([v, name, "-", "-", f"rejected: {exc}"])
                continue
            ref = fryba_moving_force(BEAM, 1.0e5, v, BEAM.L / 2, r.t)
            e = float(np.max(np.abs(r.displacement[:, 0] - ref)) / np.max(np.abs(ref)))
            tol = _phase_tol(f1, r.dt, r.t[-1])
            worst = max(worst, e / tol)
            rows.append([v, name, e, tol, "pass" if e <= tol else "FAIL"])
            if name == names[-1]:
                ax.plot(r.t * v / BEAM.L, 1e3 * r.displacement[:, 0], lw=2, alpha=0.6,
                        label=f"{name}, v = {v:g} m/s")
                ax.plot(r.t * v / BEAM.L, 1e3 * ref, "k--", lw=0.8)
    if not any(isinstance(r[2], float) for r in rows):
        raise NotRun("no beam backend accepted the moving-force scenario")
    ax.set_xlabel("force position / span")
    ax.set_ylabel("midspan displacement, mm")
    ax.set_title("dashed: Fryba series", fontsize=9)
    ax.legend(fontsize=7)
    fname = ctx.savefig(fig, "moving_force_fryba")
    return Outcome(error=worst, tolerance=1.0,
                   error_label="max over speeds and backends of (max |u - u_Fryba| / max "
                   "|u_Fryba|) / tolerance",
                   tolerance_source="2 x Newmark phase error 2 pi f1 T (2 pi f1 dt)^2 / 12 "
                   "accumulated over the crossing + 1e-4",
                   figure=fname, tables=[md_table(["v (m/s)", "backend", "rel. error",
                                                   "tolerance", "verdict"], rows)])


@case("sprung-mass-backends", "Vehicle-bridge interaction",
      "Sprung mass on a beam: modal reference, all four backends side by side",
      "Yang & Yau sprung mass (5750 kg, 1595 kN/m) at 27.78 m/s on the 25 m beam: midspan "
      "deflection, mass displacement and acceleration, contact force",
      "independent modal solution (20 analytic modes, DOP853 rtol 1e-10, "
      "validation/references.py)")
def sprung_mass(ctx: Context) -> Outcome:
    import matplotlib.pyplot as plt

    be, scm, veh = _vbi()
    br = _beam()
    fb = br.eigen(5)[0]
    v = 27.78
    t_end = BEAM.L / v
    ref = modal_reference(BEAM, [5750.0], [], [], 1.595e6, 0.0, v, t_end)
    available = be.backends()
    rows, worst, ran = [], 0.0, 0
    fig, ax = plt.subplots(1, 2, figsize=(9.5, 3.2))
    for i, name in enumerate(ALL_BACKENDS):
        if name not in available:
            rows.append([name, "-", "-", "-", "-", f"not run: backend not registered "
                         f"(available: {', '.join(available)})"])
            continue
        sc = scm.Scenario(bridge=br, vehicle=veh.sprung_mass(), speed=v)
        try:
            r = be.simulate(sc, backend=name, **EXACT_CONTACT.get(name, {}))
        except ValueError as exc:
            rows.append([name, "-", "-", "-", "-", f"rejected: {exc}"])
            continue
        ran += 1
        t = r.t
        ur = ref.deflection(t, BEAM.L / 2)
        eu = float(np.max(np.abs(r.displacement[:, 0] - ur)) / np.max(np.abs(ur)))
        zr = ref.vehicle(t)[:, 0]
        ez = float(np.max(np.abs(r.vehicle_displacement[:, 0] - zr)) / np.max(np.abs(zr)))
        ar = ref.vehicle_acc(t)[:, 0]
        ea = float(np.max(np.abs(r.vehicle_acceleration[:, 0] - ar)) / np.max(np.abs(ar)))
        Pr = ref.contact_force(t)
        eP = float(np.max(np.abs(r.contact_force[:, 0] - Pr)) / np.max(Pr))
        fv = 1.595e6 ** 0.5 / 5750.0**0.5 / (2 * math.pi)
        tol = _phase_tol(max(fb[0], fv), r.dt, t_end)
        # accelerations carry the higher bridge modes: bound by the period error of the
        # highest retained mode, (2 pi f5 dt)^2 / 12, times 2
        tol_a = 2 * (2 * math.pi * fb[-1] * r.dt) ** 2 / 12
        worst = max(worst, eu / tol, ez / tol, eP / tol, ea / tol_a)
        ok = eu <= tol and ez <= tol and eP <= tol and ea <= tol_a
        rows.append([name, eu, ez, ea, eP, f"{'pass' if ok else 'FAIL'} (tol {tol:.2e}, "
                     f"acc. {tol_a:.2e})"])
        ax[0].plot(t, 1e3 * r.displacement[:, 0], lw=2.5 - 0.5 * i, label=name)
        ax[1].plot(t, r.vehicle_acceleration[:, 0], lw=2.5 - 0.5 * i, label=name)
    if not ran:
        raise NotRun("no backend ran the sprung-mass scenario")
    tt = np.linspace(0, t_end, 600)
    ax[0].plot(tt, 1e3 * ref.deflection(tt, BEAM.L / 2), "k--", lw=0.8, label="reference")
    ax[1].plot(tt, ref.vehicle_acc(tt)[:, 0], "k--", lw=0.8, label="reference")
    ax[0].set_xlabel("t, s")
    ax[0].set_ylabel("midspan displacement, mm")
    ax[1].set_xlabel("t, s")
    ax[1].set_ylabel("mass acceleration, m/s^2")
    ax[0].legend(fontsize=7)
    fname = ctx.savefig(fig, "sprung_mass_backends")
    missing = [n for n in ALL_BACKENDS if n not in available]
    notes = [f"{ran} of 4 backends ran; coupled-fem and modal with penalty=None (exact "
             "contact, as the reference)"] + (
        [f"not run: {', '.join(missing)} (not registered in this tree)"] if missing else [])
    if "coupled-fem" in available:
        sc = scm.Scenario(bridge=br, vehicle=veh.sprung_mass(), speed=v)
        r = be.simulate(sc, backend="coupled-fem")
        zr = ref.vehicle(r.t)[:, 0]
        ez = float(np.max(np.abs(r.vehicle_displacement[:, 0] - zr)) / np.max(np.abs(zr)))
        notes.append(f"coupled-fem with its DEFAULT penalty contact (kc = 1000 kt): mass "
                     f"displacement error {ez:.2e} (the 0.1 % softer tyre shifts the phase)")
    return Outcome(error=worst, tolerance=1.0,
                   error_label="max over backends and quantities of relative error / tolerance",
                   tolerance_source="displacements and force: 2 x Newmark phase error over the "
                   "crossing (slowest of bridge f1 and vehicle f) + 1e-4; acceleration: 2 x "
                   "period error of the 5th bridge mode",
                   figure=fname, notes=notes,
                   tables=[md_table(["backend", "deflection", "mass displacement",
                                     "mass acceleration", "contact force", "verdict"], rows)])


@case("liftoff-bump", "Vehicle-bridge interaction", "Wheel lift-off over a bump on the deck",
      "quarter truck (4000 + 500 kg, ks 400 kN/m, kt 1.6 MN/m) at 20 m/s over a 60 mm x 0.6 m "
      "cosine bump at midspan: contact force history, airborne interval, midspan deflection",
      "independent modal solution with unilateral Kelvin-Voigt contact (validation/references.py)")
def liftoff(ctx: Context) -> Outcome:
    import matplotlib.pyplot as plt

    be, scm, veh = _vbi()
    br = _beam()
    fb = br.eigen(5)[0]
    ms, mu, ks, cs, kt, ct = 4000.0, 500.0, 4.0e5, 1.0e4, 1.6e6, 0.0
    v, h, ln, xb = 20.0, 0.06, 0.6, BEAM.L / 2
    t_end = BEAM.L / v
    ref = modal_reference(BEAM, [ms, mu], [ks], [cs], kt, ct, v, t_end, bumps=[(xb, h, ln)],
                          max_step=1e-4)
    rows, worst, ran = [], 0.0, 0
    fig, ax = plt.subplots(1, 2, figsize=(9.5, 3.2))
    available = be.backends()
    for name in ALL_BACKENDS:
        if name not in available:
            rows.append([name, "-", "-", "-", "-", "-", "not run: backend not registered"])
            continue
        bump = require("vbi_backends.features").Bump(x=xb, height=h, length=ln)
        sc = scm.Scenario(bridge=br, bumps=[bump],
                          vehicle=veh.quarter_car(ms=ms, mu=mu, ks=ks, cs=cs, kt=kt, ct=ct),
                          speed=v)
        try:
            r = be.simulate(sc, backend=name, **EXACT_CONTACT.get(name, {}))
        except ValueError as exc:
            rows.append([name, "-", "-", "-", "-", "-", f"rejected: {exc}"])
            continue
        ran += 1
        t = r.t
        Pr = ref.contact_force(t)
        off_ref = Pr <= 0.0
        if not off_ref.any():
            raise RuntimeError("the reference has no lift-off: the case is mis-set")
        i_ref = np.flatnonzero(off_ref)
        t_ref = (t[i_ref[0]], t[i_ref[-1]])
        lo = r.liftoff()
        if lo.count[0] != 1:
            rows.append([name, int(lo.count[0]), "-", "-", "-", "-", "FAIL: expected 1 event"])
            worst = max(worst, 10.0)
            continue
        t_b = lo.intervals[0][0]
        e_t = max(abs(t_b[0] - t_ref[0]), abs(t_b[1] - t_ref[1])) / r.dt
        P = r.contact_force[:, 0]
        dpdt = float(np.max(np.abs(np.diff(Pr))) / r.dt)
        eP = float(np.max(np.abs(P - Pr)) / np.max(Pr))
        tol_P = 2 * dpdt * r.dt / np.max(Pr)
        ur = ref.deflection(t, BEAM.L / 2)
        eu = float(np.max(np.abs(r.displacement[:, 0] - ur)) / np.max(np.abs(ur)))
        tol_u = 2 * (2 * math.pi * fb[-1] * r.dt) ** 2 / 12
        worst = max(worst, e_t / 2.0, eP / tol_P, eu / tol_u)
        ok = e_t <= 2 and eP <= tol_P and eu <= tol_u
        rows.append([name, 1, f"{t_b[0]:.4f}-{t_b[1]:.4f} (ref {t_ref[0]:.4f}-{t_ref[1]:.4f})",
                     e_t, eP, eu, f"{'pass' if ok else 'FAIL'} (force tol {tol_P:.2e}, "
                     f"deflection tol {tol_u:.2e})"])
        sel = (t > t_ref[0] - 0.08) & (t < t_ref[1] + 0.12)
        ax[0].plot(t[sel], P[sel] / 1e3, lw=2, alpha=0.6, label=name)
        ax[1].plot(t, 1e3 * r.displacement[:, 0], lw=2, alpha=0.6, label=name)
    if not ran:
        raise NotRun("no backend ran the lift-off scenario")
    tt = np.linspace(t_ref[0] - 0.08, t_ref[1] + 0.12, 800)
    ax[0].plot(tt, ref.contact_force(tt) / 1e3, "k--", lw=0.8, label="reference")
    ax[0].axvspan(*t_ref, color="0.85", label="airborne (reference)")
    ax[0].set_xlabel("t, s")
    ax[0].set_ylabel("contact force, kN")
    ax[0].legend(fontsize=7)
    tt = np.linspace(0, t_end, 800)
    ax[1].plot(tt, 1e3 * ref.deflection(tt, BEAM.L / 2), "k--", lw=0.8, label="reference")
    ax[1].set_xlabel("t, s")
    ax[1].set_ylabel("midspan displacement, mm")
    fname = ctx.savefig(fig, "liftoff_bump")
    return Outcome(error=worst, tolerance=1.0,
                   error_label="max of (airborne interval error / 2 dt), (force error / "
                   "tolerance), (deflection error / tolerance)",
                   tolerance_source="contact switching is resolved to one step: interval "
                   "ends within 2 dt, force within 2 max|dP/dt| dt; deflection: 2 x period "
                   "error of the 5th bridge mode (the impact excites it)",
                   figure=fname,
                   notes=[f"airborne interval of the reference: {t_ref[0]:.4f} - "
                          f"{t_ref[1]:.4f} s ({1e3 * (t_ref[1] - t_ref[0]):.1f} ms)"],
                   tables=[md_table(["backend", "events", "airborne interval (s)",
                                     "interval error / dt", "force error / max P",
                                     "deflection error", "verdict"], rows)])


@case("timestep-convergence", "Vehicle-bridge interaction", "Time-step convergence order",
      "sprung mass on the 25 m beam, dt = dt_max / 1 ... 16: (a) `modal` backend with the 5 "
      "modes the default dt resolves, exact contact, vs a 5-mode reference (order must be 2); "
      "(b) the full 50-element FE beam on `vertical` vs the 20-mode reference (reported)",
      "the independent modal reference; Newmark average acceleration is O(dt^2)")
def timestep(ctx: Context) -> Outcome:
    import matplotlib.pyplot as plt

    be, scm, veh = _vbi()
    br = _beam()
    v = 27.78
    t_end = BEAM.L / v
    sc0 = scm.Scenario(bridge=br, vehicle=veh.sprung_mass(), speed=v)
    _, dt_max = sc0.time_step()
    ks = (1, 2, 4, 8, 16)
    series: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    fig, ax = plt.subplots(figsize=(5.5, 3.3))
    rows, worst = [], 0.0
    if "modal" in be.backends():
        ref5 = modal_reference(BEAM, [5750.0], [], [], 1.595e6, 0.0, v, t_end, n_modes=5,
                               max_step=1e-4, rtol=1e-12)
        eu, ez, dts = [], [], []
        for k in ks:
            sc = scm.Scenario(bridge=br, vehicle=veh.sprung_mass(), speed=v, dt=dt_max / k)
            # the plain 5-mode model (static_correction=False): the reference is the
            # truncated modal model itself, so the time-step error is all that is measured
            r = be.simulate(sc, backend="modal", n_modes=5, penalty=None,
                            static_correction=False)
            ur = ref5.deflection(r.t, BEAM.L / 2)
            zr = ref5.vehicle(r.t)[:, 0]
            dts.append(r.dt)
            eu.append(float(np.max(np.abs(r.displacement[:, 0] - ur)) / np.max(np.abs(ur))))
            ez.append(float(np.max(np.abs(r.vehicle_displacement[:, 0] - zr))
                            / np.max(np.abs(zr))))
        series["modal (5 modes): deflection"] = (np.array(dts), np.array(eu))
        series["modal (5 modes): mass displacement"] = (np.array(dts), np.array(ez))
    else:
        rows.append(["modal (5 modes)", "-", "-", "not run: backend 'modal' not registered"])
    ref20 = modal_reference(BEAM, [5750.0], [], [], 1.595e6, 0.0, v, t_end, max_step=1e-4,
                            rtol=1e-12)
    eu, dts = [], []
    for k in ks[:4]:
        sc = scm.Scenario(bridge=br, vehicle=veh.sprung_mass(), speed=v, dt=dt_max / k)
        r = be.simulate(sc, backend="vertical")
        ur = ref20.deflection(r.t, BEAM.L / 2)
        dts.append(r.dt)
        eu.append(float(np.max(np.abs(r.displacement[:, 0] - ur)) / np.max(np.abs(ur))))
    series["FE beam, all modes (vertical): deflection"] = (np.array(dts), np.array(eu))
    for name, (d, e) in series.items():
        # asymptotic range: the 3 finest steps (at dt_max the 5th mode has omega dt = 0.6)
        p = float(np.polyfit(np.log(d[-3:]), np.log(e[-3:]), 1)[0])
        checked = name.startswith("modal")
        if checked:
            worst = max(worst, abs(p - 2.0))
        rows.append([name, 2.0 if checked else "(reported)", p,
                     ", ".join(f"{x:.2e}" for x in e)])
        ax.loglog(d, e, "o-", label=f"{name}: {p:.2f}")
    d0, e0 = next(iter(series.values()))
    ax.loglog(d0, e0[-1] * (d0 / d0[-1]) ** 2, "k--", lw=0.8, label="order 2")
    ax.set_xlabel("dt, s")
    ax.set_ylabel("relative error")
    ax.legend(fontsize=6)
    fname = ctx.savefig(fig, "timestep_convergence")
    if not any(r[0].startswith("modal") and isinstance(r[2], float) for r in rows):
        raise NotRun("backend 'modal' not registered: the order-2 check needs a model whose "
                     "modes are all resolved")
    fe = next(r for r in rows if r[0].startswith("FE"))
    return Outcome(error=worst, tolerance=0.2,
                   error_label="|observed order - 2| of the fully resolved (5-mode) model",
                   tolerance_source="0.2 on a slope fitted over the 3 finest of 5 steps "
                   "(scikit-fem practice: 0.1 over 3 refinements with an error cap)",
                   figure=fname,
                   notes=[f"the full FE beam converges with observed order {fe[2]:.2f}: each "
                          "resolved mode j carries a phase error ~ (omega_j dt)^2 on an "
                          "amplitude ~ j^-4, and the number of modes the step resolves grows "
                          "like dt^-1/2, so the sum behaves like dt^1.5 until every mode of the "
                          "mesh is resolved (an explanation, not a proof)"],
                   tables=[md_table(["model", "theory", "observed order",
                                     "errors (dt_max / 1, 2, 4, 8, 16)"], rows)])


#: Yang & Yau (1997) sprung-mass example: 25 m simple beam, E = 2.87 GPa, I = 2.90 m^4,
#: m = 2303 kg/m (omega_1 = 30.02 rad/s), mass 5750 kg on 1595 kN/m, 100 km/h
YY_BEAM = BeamData(25.0, 2.87e9 * 2.90, 2303.0)
YY_SPEED = 27.78
YY_DAF = 1.0912          # midspan deflection DAF as stated by the issue (4 decimals)


def _backend_names(be) -> list[str]:
    return [b for b in ALL_BACKENDS if b in be.backends()]


@case("yang-yau-1997", "Vehicle-bridge interaction",
      "Yang & Yau (1997) sprung mass on a simple beam: DAF on every backend",
      "sprung mass 5750 kg / 1595 kN/m at 27.78 m/s on the Yang & Yau 25 m beam (omega_1 = "
      "30.02 rad/s, 50 elements): midspan-deflection DAF of the reference against the "
      "published 1.0912, and of every backend against the reference",
      "own modal solution (20 analytic modes, solve_ivp DOP853 rtol 1e-10, "
      "validation/references.py), 40 modes for the truncation estimate")
def yang_yau(ctx: Context) -> Outcome:
    import matplotlib.pyplot as plt

    be, scm, veh = _vbi()
    beam = require("vbi_backends.bridges", "beam")
    br = beam(spans=[YY_BEAM.L], EI=YY_BEAM.EI, mass_per_length=YY_BEAM.m, n_elements=50)
    v, t_end = YY_SPEED, YY_BEAM.L / YY_SPEED
    m, k = 5750.0, 1.595e6
    static = m * 9.81 * YY_BEAM.L**3 / (48 * YY_BEAM.EI)
    tt = np.linspace(0.0, t_end, 20001)
    daf_ref, refs = {}, {}
    for nm in (40, 20):
        refs[nm] = modal_reference(YY_BEAM, [m], [], [], k, 0.0, v, t_end, n_modes=nm,
                                   max_step=1e-4)
        daf_ref[nm] = float(-refs[nm].deflection(tt, YY_BEAM.L / 2).min() / static)
    ref = refs[20]
    trunc = abs(daf_ref[40] - daf_ref[20])
    tol_pub = 5e-5 + trunc            # half a unit of the 4th decimal + modal truncation
    e_pub = abs(daf_ref[20] - YY_DAF)
    rows = [["reference (20 modes)", f"{daf_ref[20]:.5f}", e_pub, tol_pub,
             "pass" if e_pub <= tol_pub else "FAIL"]]
    worst = e_pub / tol_pub
    f1 = float(YY_BEAM.omega(1)[0]) / (2 * math.pi)
    fv = math.sqrt(k / m) / (2 * math.pi)
    fig, ax = plt.subplots(figsize=(6, 3.2))
    ax.plot(v * tt / YY_BEAM.L, -ref.deflection(tt, YY_BEAM.L / 2) / static, "k--", lw=0.9,
            label=f"reference, DAF {daf_ref[20]:.4f}")
    ran = 0
    for i, name in enumerate(_backend_names(be)):
        sc = scm.Scenario(bridge=br, vehicle=veh.sprung_mass(m=m, k=k), speed=v)
        r = be.simulate(sc, backend=name, **EXACT_CONTACT.get(name, {}))
        ran += 1
        daf = float(-r.displacement[:, 0].min() / static)
        e = abs(daf - daf_ref[20]) / daf_ref[20]
        tol = _phase_tol(max(f1, fv), r.dt, t_end)
        worst = max(worst, e / tol)
        rows.append([name, f"{daf:.5f}", e, tol, "pass" if e <= tol else "FAIL"])
        ax.plot(r.t * v / YY_BEAM.L, -r.displacement[:, 0] / static, lw=2.5 - 0.4 * i,
                alpha=0.7, label=f"{name}, DAF {daf:.4f}")
    if not ran:
        raise NotRun("no beam backend registered")
    ax.axhline(YY_DAF, color="grey", lw=0.6)
    ax.text(0.02, YY_DAF + 0.01, f"Yang & Yau: {YY_DAF}", fontsize=7)
    ax.set_xlabel("mass position / span")
    ax.set_ylabel("midspan deflection / static")
    ax.legend(fontsize=7)
    fname = ctx.savefig(fig, "yang_yau_1997")
    return Outcome(
        error=worst, tolerance=1.0,
        error_label="max of |DAF_ref - 1.0912| / tol_pub and, per backend, |DAF - DAF_ref| / "
        "DAF_ref / tol",
        tolerance_source="published value: half a unit of its 4th decimal (5e-5) + the "
        "reference's modal truncation |DAF_40 - DAF_20|; backends: 2 x Newmark phase error "
        "over the crossing (slowest of bridge f1 and vehicle f) + 1e-4",
        figure=fname,
        notes=[f"reference DAF {daf_ref[20]:.5f} (20 modes), {daf_ref[40]:.5f} (40 modes); "
               f"static deflection P L^3 / 48 EI = {1e3 * static:.4f} mm; coupled-fem and "
               "modal with exact contact (penalty=None)",
               "beam data as reproduced in the literature for Yang & Yau (1997): L = 25 m, "
               "E = 2.87 GPa, I = 2.90 m^4, m = 2303 kg/m (omega_1 = 30.02 rad/s); the "
               "project's default beam (E I = 4.865e10, 18358 kg/m) gives DAF 1.151 instead"],
        tables=[md_table(["model", "DAF", "error", "tolerance", "verdict"], rows)])


#: three equal spans on pinned supports, the project's beam section (EI, m)
HENCHI_SPANS = (20.0, 20.0, 20.0)
HENCHI_EI, HENCHI_M, HENCHI_P = 4.865e10, 18358.0, 1.0e5


@case("henchi-multispan", "Vehicle-bridge interaction",
      "Moving force on a three-span continuous beam (Henchi et al. multi-span problem)",
      "constant 100 kN force at 20 and 35 m/s over a 3 x 20 m continuous beam on pinned "
      "supports (60 elements): midspan deflection histories of the three spans on every "
      "backend",
      "own modal solution: analytic continuous-beam modes (roots of the span-condition "
      "determinant, 40 modes) and Duhamel integrals by cumulative Simpson quadrature "
      "(validation/references.py)")
def henchi_multispan(ctx: Context) -> Outcome:
    import matplotlib.pyplot as plt

    be, scm, veh = _vbi()
    beam = require("vbi_backends.bridges", "beam")
    br = beam(spans=list(HENCHI_SPANS), EI=HENCHI_EI, mass_per_length=HENCHI_M,
              n_elements=60)
    modes = continuous_beam_modes(HENCHI_SPANS, HENCHI_EI, HENCHI_M, 40)
    modes20 = continuous_beam_modes(HENCHI_SPANS, HENCHI_EI, HENCHI_M, 20)
    mids = np.cumsum(HENCHI_SPANS) - 0.5 * np.asarray(HENCHI_SPANS)
    length = float(np.sum(HENCHI_SPANS))
    f_group = float(modes.omega[len(HENCHI_SPANS) - 1]) / (2 * math.pi)
    rows, worst = [], 0.0
    fig, axs = plt.subplots(1, 2, figsize=(10, 3.2), sharey=True)
    names = _backend_names(be)
    if not names:
        raise NotRun("no beam backend registered")
    for ax, v in zip(axs, (20.0, 35.0)):
        t_end = length / v
        ref = moving_force_modal(modes, HENCHI_P, v, t_end)
        ref20 = moving_force_modal(modes20, HENCHI_P, v, t_end)
        for i, name in enumerate(names):
            sc = scm.Scenario(bridge=br, vehicle=veh.moving_force(HENCHI_P), speed=v)
            r = be.simulate(sc, backend=name)
            assert np.allclose(r.output_x[:3], mids)
            u_ref = ref(r.t, mids)
            trunc = float(np.max(np.abs(ref20(r.t, mids) - u_ref)) / np.max(np.abs(u_ref)))
            # the Newmark phase error only acts on the dynamic part of the response
            u_qs = -HENCHI_P * (modes.shapes(v * r.t).T / modes.omega**2) @ modes.shapes(mids)
            dyn = float(np.max(np.abs(u_ref - u_qs)) / np.max(np.abs(u_ref)))
            tol = dyn * (_phase_tol(f_group, r.dt, t_end) - 1e-4) + 1e-4 + trunc
            e = [float(np.max(np.abs(r.displacement[:, k] - u_ref[:, k]))
                       / np.max(np.abs(u_ref[:, k]))) for k in range(3)]
            worst = max(worst, max(e) / tol)
            rows.append([v, name, *e, tol, "pass" if max(e) <= tol else "FAIL"])
            if i == 0:
                for k in range(3):
                    ax.plot(r.t * v, 1e3 * r.displacement[:, k], lw=2, alpha=0.6,
                            label=f"{name}, midspan {k + 1}")
        tt = np.linspace(0, t_end, 1500)
        ax.plot(tt * v, 1e3 * ref(tt, mids), "k--", lw=0.8)
        ax.set_title(f"v = {v:g} m/s (dashed: reference; other backends: table)", fontsize=9)
        ax.set_xlabel("force position, m")
    axs[0].set_ylabel("midspan deflections, mm")
    axs[0].legend(fontsize=7)
    fname = ctx.savefig(fig, "henchi_multispan")
    freqs = ", ".join(f"{x:.3f}" for x in modes.omega[:3] / (2 * math.pi))
    bl = ", ".join(f"{x:.4f}" for x in modes.beta[:3] * HENCHI_SPANS[0])
    return Outcome(
        error=worst, tolerance=1.0,
        error_label="max over speeds, backends and spans of (max |u - u_ref| / max |u_ref|) "
        "/ tolerance",
        tolerance_source="2 x Newmark phase error (rad) over the crossing at the highest "
        f"frequency of the first mode group (f_3 = {f_group:.2f} Hz) times the dynamic part "
        "of the reference (max |u_ref - u_quasi-static| / max |u_ref|) + 1e-4, plus the "
        "reference's truncation (20 vs 40 modes)",
        figure=fname,
        notes=[f"reference frequencies f1-f3 = {freqs} Hz (beta L = {bl}, the known pi, "
               "3.5564, 4.2975 of three equal spans)",
               "problem class of Henchi et al. (multi-span beams under moving loads); "
               "spans and section are this project's choice, not the paper's numbers"],
        tables=[md_table(["v (m/s)", "backend", "span 1", "span 2", "span 3", "tolerance",
                          "verdict"], rows)])
