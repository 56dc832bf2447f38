"""Drive-by references: a light sprung mass crossing a simply supported beam on a smooth
road against the closed form of Yang, Lin & Yau (2004).

The reference (:func:`yly_vehicle`) is written here from the physical data only: the
first-mode moving-load response of the beam, the contact-point motion it gives the
vehicle, and the exact response of the undamped sprung mass to it from rest; nothing
of it goes through the toolkit's backends.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .harness import Context, Outcome, case, md_table, require

#: the project's 25 m beam and a light test vehicle (mass ratio 0.2 %)
L, EI, MU = 25.0, 4.865e10, 18358.0
M_V, K_V = 1000.0, 1.0e5
G = 9.81


def yly_vehicle(t: np.ndarray, speed: float, span: float = L, ei: float = EI,
                mu: float = MU, m_v: float = M_V, k_v: float = K_V, g: float = G
                ) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form contact-point and vehicle displacement (m, up) of Yang, Lin & Yau (2004).

    First beam mode only, the vehicle's weight as the moving load (its dynamic force on
    the bridge neglected: light vehicle), the vehicle at rest at static equilibrium when
    it enters the deck at ``t = 0``:

    ``u_c = D / (1 - S^2) [(1 - cos 2 w_d t) / 2 - S / 2 (cos (w_b - w_d) t - cos (w_b + w_d) t)]``

    with ``D = -2 m_v g L^3 / (pi^4 EI)``, ``w_d = pi v / L``, ``S = w_d / w_b``; the
    sprung mass ``q'' + w_v^2 q = w_v^2 u_c`` from ``q = q' = 0``: each harmonic
    ``A cos(W t)`` of ``u_c`` gives ``A w_v^2 / (w_v^2 - W^2) cos(W t)``, plus the free
    vibration ``-q_p(0) cos(w_v t)`` that starts it from rest.

    Returns
    -------
    u_c, q : ndarray, shape (nt,)
    """
    wb = (math.pi / span) ** 2 * math.sqrt(ei / mu)
    wd = math.pi * speed / span
    s = wd / wb
    wv = math.sqrt(k_v / m_v)
    d = -2 * m_v * g * span**3 / (math.pi**4 * ei) / (1 - s**2)
    terms = [(0.5 * d, 0.0), (-0.5 * d, 2 * wd), (-0.5 * s * d, wb - wd), (0.5 * s * d, wb + wd)]
    uc = sum(a * np.cos(w * t) for a, w in terms)
    qp = [(a * wv**2 / (wv**2 - w**2), w) for a, w in terms]
    q = sum(a * np.cos(w * t) for a, w in qp) - sum(a for a, _ in qp) * np.cos(wv * t)
    return uc, q


def simulate_crossing(speed: float, backend: str = "modal", **options):
    """The toolkit's run of the same crossing: (result, vehicle, on-deck mask)."""
    vbi = require("vbi_backends")
    br = vbi.bridges.beam(spans=[L], EI=EI, mass_per_length=MU, n_elements=40)
    veh = vbi.vehicles.sprung_mass(m=M_V, k=K_V)
    sc = vbi.Scenario(bridge=br, vehicle=veh, speed=speed, approach=0.0)
    res = vbi.simulate(sc, backend=backend, **options)
    return res, veh, res.on_deck[:, 0]


def yly_check(speed: float, backend: str = "modal") -> dict[str, float]:
    """Spectral peaks of the simulated vehicle against the closed form (in units of the
    record's resolution 1 / T) and the rms difference of the displacement histories."""
    from vbi_backends.driveby.identify import peak_frequency, yang_lin_yau_frequencies

    res, veh, on = simulate_crossing(speed, backend)
    t = res.t[on] - res.t[on][0]
    T = t[-1]
    fb = math.pi / (2 * L**2) * math.sqrt(EI / MU)
    fv = math.sqrt(K_V / M_V) / (2 * math.pi)
    fr = yang_lin_yau_frequencies(fb, speed, L)
    acc = res.vehicle_acceleration[on, 0]
    peak_b = peak_frequency(acc, res.dt, (0.7 * fb, 1.3 * fb))
    peak_v = peak_frequency(acc, res.dt, (0.5 * fv, 0.5 * (fv + fb)))
    cp = res.contact_point_response(veh)[on, 0]
    peak_d = peak_frequency(cp, res.dt, (0.25 / T, 0.5 * fv))
    # histories: the closed form's own model (first mode only, no static correction)
    r1, _, on1 = simulate_crossing(speed, backend, n_modes=1, static_correction=False)
    q1 = r1.vehicle_displacement[on1, 0]
    c1 = r1.contact_point_response(veh)[on1, 0]
    uc_ref, q_ref = yly_vehicle(r1.t[on1] - r1.t[on1][0], speed)
    rms = float(np.sqrt(np.mean((q1 - q_ref) ** 2)) / np.sqrt(np.mean(q_ref**2)))
    rms_c = float(np.sqrt(np.mean((c1 - uc_ref) ** 2)) / np.sqrt(np.mean(uc_ref**2)))
    return {"T": T, "f_b": fb, "f_v": fv, "f_driving": fr["driving"],
            "peak_bridge": peak_b, "peak_vehicle": peak_v, "peak_driving": peak_d,
            "err_bridge": abs(peak_b - fb) * T, "err_vehicle": abs(peak_v - fv) * T,
            "err_driving": abs(peak_d - fr["driving"]) * T, "rms_q": rms, "rms_uc": rms_c}


@case("ref-driveby-yang-lin-yau", "Independent references",
      "Drive-by: vehicle spectral peaks on a beam against Yang, Lin & Yau (2004)",
      "a 1000 kg sprung mass (100 kN/m, 1.59 Hz) crossing the 25 m beam (4.12 Hz, 40 "
      "elements, undamped) on a smooth road at 2 and 5 m/s (`modal`): spectral peaks of the "
      "vehicle acceleration at the bridge frequency (the merged f_b +- v/2L pair) and at the "
      "vehicle frequency, of the contact-point response at the driving frequency v/L; rms "
      "difference of the vehicle displacement and contact-point histories on the closed "
      "form's own model (`modal`, 1 mode, no static correction)",
      "closed form of Yang, Lin & Yau (2004), J. Sound Vib. 272: first-mode moving-load "
      "beam response at the contact point and the exact sprung-mass response from rest "
      "(validation/cases_driveby.py)")
def ref_driveby_yly(ctx: Context) -> Outcome:
    rows, worst = [], 0.0
    checks = [yly_check(v) for v in (2.0, 5.0)]
    for v, c in zip((2.0, 5.0), checks):
        worst = max(worst, c["err_bridge"], c["err_vehicle"], c["err_driving"])
        rows.append([f"{v:g}", f"{c['T']:.2f}", f"{c['peak_bridge']:.3f} / {c['f_b']:.3f}",
                     f"{c['peak_vehicle']:.3f} / {c['f_v']:.3f}",
                     f"{c['peak_driving']:.3f} / {c['f_driving']:.3f}",
                     f"{100 * c['rms_q']:.2f}", f"{100 * c['rms_uc']:.2f}"])
    figure = None
    try:
        import matplotlib.pyplot as plt

        res, veh, on = simulate_crossing(5.0)
        t = res.t[on] - res.t[on][0]
        uc_ref, q_ref = yly_vehicle(t, 5.0)
        fig, ax = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
        ax[0].plot(t, res.contact_point_response(veh)[on, 0] * 1e3, label="toolkit (modal)")
        ax[0].plot(t, uc_ref * 1e3, "--", label="closed form")
        ax[0].set_ylabel("contact point [mm]")
        ax[0].legend()
        ax[1].plot(t, res.vehicle_displacement[on, 0] * 1e3)
        ax[1].plot(t, q_ref * 1e3, "--")
        ax[1].set_ylabel("vehicle [mm]")
        ax[1].set_xlabel("t on the deck [s]")
        figure = ctx.savefig(fig, "driveby_yang_lin_yau")
    except ImportError:
        pass
    table = md_table(["v [m/s]", "T [s]", "bridge peak / f_b [Hz]", "vehicle peak / f_v [Hz]",
                      "driving peak / v/L [Hz]", "rms diff. q [%]", "rms diff. u_c [%]"], rows)
    rms_worst = max(c["rms_q"] for c in checks)
    return Outcome(worst, 1.0, "largest peak-frequency error in units of the record's "
                   "resolution 1/T", "the resolution of the record (1/T, T = L/v); and the "
                   "vehicle history within 1 % (5 x the neglected interaction, mass ratio "
                   "0.2 %)", figure=figure, tables=[table],
                   passed=bool(worst <= 1.0 and rms_worst <= 0.01),
                   notes=[f"the f_b +- v/2L pair is v/L = 1/T apart: one merged peak on a "
                          f"crossing record; the driving component is one cycle over the "
                          f"record, its windowed peak lies below v/L (within 1/T); the "
                          f"vehicle history differs by {100 * rms_worst:.2f} % rms (the "
                          f"closed form neglects the vehicle's dynamic force on the beam)"])


# ---- damage references ----------------------------------------------------------------

def stepped_beam_frequencies(segments: list[tuple[float, float, float]], n_modes: int = 3,
                             f_max: float | None = None) -> np.ndarray:
    """Exact natural frequencies (Hz) of a simply supported Euler-Bernoulli beam made of
    uniform segments, by the transfer matrix of the continuous beam (no discretisation).

    In each segment of length ``l``, bending stiffness ``EI`` and mass ``mu`` the state
    ``y = (w, w', EI w'', EI w''')`` is carried by the Krylov functions of
    ``beta x`` (``beta^4 = omega^2 mu / EI``); ``w = EI w'' = 0`` at both ends leaves a 2 x 2
    determinant in ``omega`` whose roots are bracketed on a fine grid and refined by
    Brent's method (to round-off).

    Parameters
    ----------
    segments : list of (length m, EI N m^2, mu kg/m)
    n_modes : int
    f_max : float, optional
        Upper end of the search, Hz (default: 1.5 n_modes^2 times the first frequency of
        the uniform beam with the stiffest segment and the lightest mass).

    Returns
    -------
    ndarray, shape (n_modes,)
    """
    from scipy.optimize import brentq

    span = sum(s[0] for s in segments)

    def det(omega: float) -> float:
        t = np.eye(4)
        for ln, ei, mu in segments:
            b = (omega**2 * mu / ei) ** 0.25
            z = b * ln
            ch, sh, c, s = math.cosh(z), math.sinh(z), math.cos(z), math.sin(z)
            S, T, U, V = (ch + c) / 2, (sh + s) / 2, (ch - c) / 2, (sh - s) / 2
            seg = np.array([[S, T / b, U / (ei * b**2), V / (ei * b**3)],
                            [b * V, S, T / (ei * b), U / (ei * b**2)],
                            [ei * b**2 * U, ei * b * V, S, T / b],
                            [ei * b**3 * T, ei * b**2 * U, b * V, S]])
            t = seg @ t
        return float(t[0, 1] * t[2, 3] - t[0, 3] * t[2, 1])

    if f_max is None:
        ei, mu = max(s[1] for s in segments), min(s[2] for s in segments)
        f_max = 1.5 * n_modes**2 * math.pi / (2 * span**2) * math.sqrt(ei / mu)
    grid = 2 * math.pi * np.linspace(1e-3 * f_max, f_max, 300 * n_modes)
    vals = np.array([det(w) for w in grid])
    roots = [brentq(det, grid[i], grid[i + 1], xtol=1e-14, rtol=1e-15)
             for i in np.flatnonzero(np.sign(vals[:-1]) * np.sign(vals[1:]) < 0)]
    if len(roots) < n_modes:
        raise ValueError(f"found {len(roots)} frequencies below f_max={f_max:g} Hz; "
                         f"n_modes={n_modes} asked for")
    return np.asarray(roots[:n_modes]) / (2 * math.pi)


def perturbation_shifts(K, M, dK, n_modes: int, healthy: tuple | None = None
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eigenvalue shifts (rad^2/s^2) of ``K + dK`` against ``K`` (mass ``M``), modes 1..n:
    the exact ones and the first- and second-order Rayleigh-Schroedinger perturbation
    ``d1 = phi_k^T dK phi_k``, ``d2 = d1 + sum_{j != k} (phi_j^T dK phi_k)^2 /
    (lambda_k - lambda_j)`` over every mode of the model (dense, mass-normalised modes;
    distinct eigenvalues). ``healthy``: ``scipy.linalg.eigh(K, M)`` if already computed.

    Returns
    -------
    exact, first, second : ndarray, shape (n_modes,)
    """
    from scipy.linalg import eigh

    k, m, d = (np.asarray(a.toarray() if hasattr(a, "toarray") else a, dtype=float)
               for a in (K, M, dK))
    lam, phi = eigh(k, m) if healthy is None else healthy
    lam_d = eigh(k + d, m, eigvals_only=True)
    g = phi.T @ d @ phi
    first = np.diag(g)[:n_modes].copy()
    second = first.copy()
    for i in range(n_modes):
        others = np.arange(lam.size) != i
        second[i] += np.sum(g[others, i] ** 2 / (lam[i] - lam[others]))
    return lam_d[:n_modes] - lam[:n_modes], first, second


def local_damage_check(alphas=(0.02, 0.05, 0.1), x=(10.0, 13.75), n_elements: int = 20,
                       n_modes: int = 3) -> list[dict[str, Any]]:
    """A beam segment's stiffness loss: the toolkit's damaged-beam eigenvalues and the
    first- and second-order perturbations against the exact continuous stepped beam.

    Returns one dict per alpha: relative errors (on the eigenvalue shift, per mode) of
    the toolkit's FE (``fe``), first-order (``first``) and second-order (``second``)."""
    vbi = require("vbi_backends")
    damage = require("vbi_backends.damage")
    br = vbi.bridges.beam(spans=[L], EI=EI, mass_per_length=MU, n_elements=n_elements)
    xe = br.x_nodes
    mid = 0.5 * (xe[:-1] + xe[1:])
    inside = (mid > x[0]) & (mid < x[1])
    lo, hi = xe[:-1][inside][0], xe[1:][inside][-1]
    ke = damage.element_stiffness(br, x=x)
    f0 = stepped_beam_frequencies([(L, EI, MU)], n_modes)
    rows = []
    for a in alphas:
        exact_fe, first, second = perturbation_shifts(br.K, br.M, -a * ke, n_modes)
        fd = stepped_beam_frequencies([(lo, EI, MU), (hi - lo, (1 - a) * EI, MU),
                                       (L - hi, EI, MU)], n_modes)
        ref = (2 * math.pi * fd) ** 2 - (2 * math.pi * f0) ** 2
        fe_d = damage.girder_segment(br, a, 0, x=x).eigen(n_modes)[0]
        fe_0 = br.eigen(n_modes)[0]
        fe = (2 * math.pi * fe_d) ** 2 - (2 * math.pi * fe_0) ** 2
        rows.append({"alpha": a, "region": (lo, hi), "ref": ref,
                     "fe": np.abs(fe / ref - 1), "fe_dense": np.abs(exact_fe / ref - 1),
                     "first": np.abs(first / ref - 1), "second": np.abs(second / ref - 1)})
    return rows


def _coarse_deck():
    """The 4-girder deck of tests/test_damage.py (20 x 8 mesh, 1120 DOFs)."""
    vbi = require("vbi_backends")
    from vbi_backends.bridges.presets import AASHTO_TYPE_IV

    return vbi.bridges.girder_deck(spans=[25.0], width=9.6, n_girders=4, girder=AASHTO_TYPE_IV,
                                   deck_thickness=0.22, girder_offset=0.85, mesh=(20, 8),
                                   damping=0.02)


@case("ref-damage-modulus", "Independent references",
      "Damage: a uniform modulus loss scales every frequency by sqrt(1 - alpha)",
      "`damage.modulus` (K_d = (1 - alpha) K, M unchanged) on the 4-girder deck (20 x 8 "
      "mesh) and a 20 m x 8 m slab, alpha = 0.02, 0.1, 0.3, the 6 / 4 lowest modes",
      "the exact scaling of the generalised eigenproblem: K phi = lambda M phi gives "
      "(1 - alpha) K phi = (1 - alpha) lambda M phi")
def ref_damage_modulus(ctx: Context) -> Outcome:
    vbi = require("vbi_backends")
    damage = require("vbi_backends.damage")
    models = [("girder deck", _coarse_deck(), 6),
              ("slab", vbi.bridges.slab(length=20.0, width=8.0, thickness=0.6, mesh=(16, 6)), 4)]
    rows, worst = [], 0.0
    for name, br, k in models:
        f0 = br.eigen(k)[0]
        for a in (0.02, 0.1, 0.3):
            err = float(np.max(np.abs(damage.modulus(br, a).eigen(k)[0] / f0
                                      - math.sqrt(1 - a))))
            worst = max(worst, err)
            rows.append([name, f"{a:g}", f"{f0[0]:.3f}", f"{err:.1e}"])
    table = md_table(["model", "alpha", "f_1 healthy [Hz]", "max |f_d / f - sqrt(1 - alpha)|"],
                     rows)
    return Outcome(worst, 1e-10, "largest deviation of a frequency ratio from sqrt(1 - alpha)",
                   "the eigen-solver's round-off (~1e-13 here), well inside the issue's 1e-10",
                   tables=[table])


def _deck_local_rows() -> list[list[str]]:
    """First- and second-order perturbation errors of local losses on the girder deck,
    against the deck's own damaged eigenvalues (dense, every mode)."""
    damage = require("vbi_backends.damage")
    from scipy.linalg import eigh

    deck = _coarse_deck()
    healthy = eigh(deck.K.toarray(), deck.M.toarray())
    rows = []
    for label, kw in (("whole girder 1", {"part": "girders", "girder_index": 1}),
                      ("girder 0, x = 5-12 m", {"part": "girders", "girder_index": 0,
                                                "x": (5.0, 12.0)})):
        ke = damage.element_stiffness(deck, **kw)
        for a in (0.05, 0.1):
            exact, first, second = perturbation_shifts(deck.K, deck.M, -a * ke, 4, healthy)
            rel1 = np.abs(first / exact - 1)
            rel2 = np.abs(second / exact - 1)
            rows.append([label, f"{a:g}", f"{100 * rel1[0]:.2f}", f"{100 * rel1.max():.2f}",
                         f"{100 * rel2[0]:.3f}", f"{100 * rel2.max():.3f}"])
    return rows


@case("ref-damage-local", "Independent references",
      "Damage: local stiffness loss against the exact stepped beam and perturbation theory",
      "a loss alpha = 0.02, 0.05, 0.1 of EI over x = 10-13.75 m of the 25 m beam (20 "
      "elements; `damage.girder_segment`), modes 1-3: the toolkit's damaged eigenvalues, the "
      "first-order Rayleigh quotient (-alpha phi^T K_e phi) and the second-order perturbation "
      "(every mode of the FE beam) against the exact continuous stepped beam; on the 4-girder "
      "deck, a whole girder and a girder segment: first and second order against the deck's "
      "own damaged eigenvalues",
      "exact frequencies of the simply supported stepped Euler-Bernoulli beam by its "
      "transfer matrix (Krylov functions, roots by Brent's method; written in "
      "validation/cases_driveby.py, no toolkit code)")
def ref_damage_local(ctx: Context) -> Outcome:
    checks = local_damage_check()
    rows = [[f"{c['alpha']:g}", f"{100 * c['fe'].max():.4f}", f"{100 * c['first'][0]:.2f}",
             f"{100 * c['first'].max():.2f}", f"{100 * c['second'][0]:.3f}",
             f"{100 * c['second'].max():.3f}"] for c in checks]
    beam = md_table(["alpha", "toolkit FE [%]", "1st order, mode 1 [%]", "1st order, worst [%]",
                     "2nd order, mode 1 [%]", "2nd order, worst [%]"], rows)
    deck = md_table(["girder deck loss", "alpha", "1st order, mode 1 [%]",
                     "1st order, worst [%]", "2nd order, mode 1 [%]", "2nd order, worst [%]"],
                    _deck_local_rows())
    fe = max(float(c["fe"].max()) for c in checks)
    second = max(float(c["second"].max()) for c in checks)
    first_ok = [c["alpha"] for c in checks if c["first"].max() <= 0.05]
    first_at = {c["alpha"]: float(c["first"].max()) for c in checks}
    slope = first_at[0.1] / first_at[0.05]
    return Outcome(second, 0.05, "largest relative error of the second-order eigenvalue "
                   "shift (modes 1-3, alpha <= 0.1) against the exact stepped beam",
                   "the issue's 5 % for alpha <= 10 %; the toolkit's damaged FE beam itself "
                   "within 0.1 % of the exact shift (Hermite elements, O(h^4))",
                   tables=[beam, deck], passed=bool(second <= 0.05 and fe <= 1e-3),
                   notes=[f"the toolkit's damaged beam gives the exact shift within "
                          f"{100 * fe:.4f} %",
                          f"first order (the issue's Rayleigh quotient) holds the 5 % bound "
                          f"only for alpha <= {max(first_ok, default=0):g} on a segment "
                          f"(worst {100 * first_at[0.1]:.1f} % at alpha = 0.1); its error "
                          f"grows linearly with alpha (x{slope:.2f} from 0.05 to 0.1, "
                          f"first-order theory: x2), as the curvature concentrates in the "
                          f"soft region",
                          f"second order holds it for every alpha <= 0.1 (worst "
                          f"{100 * second:.2f} %), quadratic in alpha",
                          "on the girder deck a whole girder's loss barely changes the mode "
                          "shapes (first order within 5 %), a segment's does not (second "
                          "table)"])


def reconstruction_check(speed: float = 5.0, approach: float = 40.0) -> dict[str, float]:
    """Contact-point response of a quarter car on the 25 m beam on a smooth road,
    reconstructed from the axle and body accelerations (high-pass 0.2 Hz, order 4, zero
    phase) against the exact one (``z_u - F_c / k_t``), both band-passed to 0.5-20 Hz;
    relative rms over the samples on the deck. ``approach`` (m) is the run-in before the
    deck: the high-pass's start transient must have died out when the deck begins."""
    vbi = require("vbi_backends")
    db = require("vbi_backends.driveby")
    br = vbi.bridges.beam(n_elements=20)
    veh = vbi.vehicles.quarter_car()
    res = vbi.simulate(vbi.Scenario(bridge=br, vehicle=veh, speed=speed, approach=approach),
                       backend="modal")
    exact = res.contact_point_response(veh)
    rec = db.contact_point_from_accelerations(res, veh, highpass=0.2, order=4)
    on = res.on_deck[:, 0]
    bx, brc = (db.band_pass(x, res.dt, (0.5, 20.0)) for x in (exact, rec))
    err = float(np.sqrt(np.mean((bx - brc)[on] ** 2)) / np.sqrt(np.mean(bx[on] ** 2)))
    return {"err": err, "peak": float(np.max(np.abs(bx[on]))), "T": float(on.sum() * res.dt)}


@case("ref-driveby-contact-reconstruction", "Independent references",
      "Drive-by: contact-point response reconstructed from accelerations",
      "a quarter car at 5, 10 and 15 m/s over the 25 m beam on a smooth road (`modal`, 40 m "
      "run-in): the contact-point response from the double-integrated axle and body "
      "accelerations (`driveby.contact_point_from_accelerations`, high-pass 0.2 Hz) against "
      "the exact `z_u - F_c / k_t` of the recorded states, both band-passed to 0.5-20 Hz; "
      "for information the same with a 10 m run-in",
      "the recorded vehicle states and contact forces (the exact contact point); the "
      "reconstruction sees only what an accelerometer pair would")
def ref_driveby_reconstruction(ctx: Context) -> Outcome:
    rows, worst, short = [], 0.0, 0.0
    for v in (5.0, 10.0, 15.0):
        c, s = reconstruction_check(v, 40.0), reconstruction_check(v, 10.0)
        worst, short = max(worst, c["err"]), max(short, s["err"])
        rows.append([f"{v:g}", f"{c['T']:.2f}", f"{1e3 * c['peak']:.4f}",
                     f"{100 * c['err']:.2f}", f"{100 * s['err']:.2f}"])
    table = md_table(["v [m/s]", "on deck [s]", "band-passed peak [mm]",
                      "rms diff., 40 m run-in [%]", "rms diff., 10 m run-in [%]"], rows)
    return Outcome(worst, 0.01, "largest relative rms difference in 0.5-20 Hz on the deck "
                   "(40 m run-in)", "the issue's 1 % rms", tables=[table],
                   notes=[f"with a 10 m run-in the difference reaches {100 * short:.1f} %: "
                          f"the zero-phase 0.2 Hz high-pass that removes the integration "
                          f"drift has a start (and end) transient of a few seconds, which "
                          f"must lie before the deck; a sensor record needs that run-in "
                          f"(about 1 / f_highpass)"])
