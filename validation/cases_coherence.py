"""Verification cases for the coherence of parallel tracks and the coherent track generator."""

from __future__ import annotations

import math

import numpy as np

from ._stats import band_average, welch_segments
from .cases_roads import _bessel_k, _reference_coherence
from .harness import Context, NotRun, Outcome, case, md_table, require


@case("coherence-semi-analytical", "Coherence of parallel tracks",
      "Semi-analytical coherence vs closed form and independent quadrature",
      "`rs.coherence` (J1 route, ISO C with its 2D spectrum continued to n_outer = 8 n_max; "
      "QUADPACK route, unbounded w = 1.5..3)",
      "independent quadrature of S2r (ISO C) and the Bessel-K form "
      "2^(1-w/2)/Gamma(w/2) x^(w/2) K_{w/2}(x) (unbounded)")
def coherence_semi(ctx: Context) -> Outcome:
    import matplotlib.pyplot as plt

    import roadsurf as rs

    coherence = require("roadsurf.coherence", "coherence")
    psd = rs.ISO8608("C")
    n = np.geomspace(0.011, 2.8, ctx.n(10, 40))
    rows, worst = [], 0.0
    fig, ax = plt.subplots(1, 2, figsize=(9.5, 3.3))
    for b, col in ((1.0, "C0"), (1.83, "C1"), (2.5, "C2")):
        g = coherence(psd, n, b)
        r = _reference_coherence(psd, n, b)
        e = float(np.max(np.abs(g - r)))
        worst = max(worst, e)
        rows.append(["ISO C, band [0.011, 2.83], n_outer 22.64", 2.0, b,
                     "J1 route vs quadrature of S2r", e])
        ax[0].semilogx(n, g, color=col, label=f"b = {b} m, ISO C")
        ax[0].semilogx(n, coherence(psd, n, b, n_outer=psd.n_max), color=col, ls="--",
                       lw=0.6)
        ax[0].semilogx(n, _bessel_k(n, b), color=col, ls=":", lw=1)
    ax[0].set_title("solid: ISO C (J1 route); dashed: former hard band; dotted: x K1(x)",
                    fontsize=7)
    ax[0].set_xlabel("n, cycles/m")
    ax[0].set_ylabel("coherence")
    ax[0].legend(fontsize=7)
    x = 2 * math.pi * n * 1.83
    for w in (1.5, 2.0, 2.5, 3.0):
        pu = rs.ISO8608(gd0=256e-6, w=w, n_min=0.0, n_max=math.inf)
        gq = coherence(pu, n, 1.83, method="quad")
        ref = _bessel_k(n, 1.83, w)
        e = float(np.max(np.abs(gq - ref)))
        worst = max(worst, e)
        rows.append(["unbounded power law", w, 1.83, "QUADPACK route vs Bessel-K", e])
        ax[1].semilogx(x, gq, "o", ms=3, label=f"w = {w} (quad)")
        ax[1].semilogx(x, ref, "k", lw=0.7)
    ax[1].set_xlabel("x = 2 pi n b")
    ax[1].set_title("unbounded: points semi-analytical, lines Bessel-K", fontsize=8)
    ax[1].legend(fontsize=7)
    fname = ctx.savefig(fig, "coherence_semi_analytical")
    # issue 13.1: the coherence on the reporting band against the Matern form, b in [0.5, 3]
    nd = np.geomspace(0.011, 2.83, ctx.n(60, 300))[None, :]
    bd = np.linspace(0.5, 3.0, ctx.n(6, 26))[:, None]
    dev = {w: float(np.max(np.abs(coherence(rs.ISO8608(gd0=256e-6, w=w), nd, bd)
                                  - _bessel_k(nd, bd, w)))) for w in (2.0, 2.5)}
    old = float(np.max(np.abs(coherence(psd, nd, bd, n_outer=psd.n_max) - _bessel_k(nd, bd))))
    notes = [f"max |gamma - M_w| over the reporting band, b in [0.5, 3] m: {dev[2.0]:.4f} "
             f"(w = 2), {dev[2.5]:.4f} (w = 2.5) with the default outer band (issue 13 target "
             f"0.005); {old:.3f} with the former hard band (n_outer = n_max), whose coherence "
             "returns to 1 at n_max"]
    return Outcome(error=worst, tolerance=1e-8, error_label="max |gamma - gamma_ref|",
                   tolerance_source="reference quadratures run at relative accuracy 1e-9 "
                   "(QUADPACK epsrel); the J1 route's Gauss-Legendre panels are more accurate",
                   figure=fname, notes=notes,
                   tables=[md_table(["spectrum", "w", "b (m)", "comparison", "max abs error"],
                                    rows)])


@case("coherence-fits", "Coherence of parallel tracks",
      "Fitted closed-form coherence models per class and waviness",
      "`rs.fit_coherence` for every model, ISO classes A-C (w = 2) and class C with w = 1.5..3, "
      "separations b = 1.0, 1.83, 2.5 m",
      "the semi-analytical coherence the models are fitted to (verified in "
      "coherence-semi-analytical)")
def coherence_fits(ctx: Context) -> Outcome:
    import matplotlib.pyplot as plt

    import roadsurf as rs

    fit_coherence = require("roadsurf.coherence", "fit_coherence")
    models = list(require("roadsurf.coherence", "coherence_models")())
    cases = [("A", 2.0), ("B", 2.0), ("C", 2.0), ("C", 1.5), ("C", 2.5), ("C", 3.0)]
    rows, worst_default, per_model = [], 0.0, {}
    fits_c = {}
    for cl, w in cases:
        psd = rs.ISO8608(cl, w=w) if w != 2.0 else rs.ISO8608(cl)
        for m in models:
            f = fit_coherence(psd, b=[1.0, 1.83, 2.5], model=m)
            pars = ", ".join(f"{k}={v:.4g}" + (f" (+-{f.stderr[k]:.1g})" if f.stderr[k] else "")
                             for k, v in f.values.items())
            rows.append([cl, w, m, pars, f.max_error, f.rms_error])
            per_model[m] = max(per_model.get(m, 0.0), f.max_error)
            if m == "bessel":
                worst_default = max(worst_default, f.max_error)
            if cl == "C" and w == 2.0:
                fits_c[m] = f
    fig, ax = plt.subplots(figsize=(5.8, 3.4))
    any_fit = next(iter(fits_c.values()))
    nn = any_fit.n
    ib = 1
    ax.semilogx(nn, any_fit.target[ib], "k", lw=2, label="semi-analytical, b = 1.83 m")
    for m, f in fits_c.items():
        ax.semilogx(nn, f(nn, 1.83), lw=1, label=f"{m} (max err {f.max_error:.3f})")
    ax.set_xlabel("n, cycles/m")
    ax.set_ylabel("coherence")
    ax.set_title("ISO C, w = 2: fitted closed forms", fontsize=9)
    ax.legend(fontsize=7)
    fname = ctx.savefig(fig, "coherence_fits")
    # class independence: gamma depends on the spectrum's SHAPE only (w and band), not Gd(n0)
    ab = [r for r in rows if r[1] == 2.0 and r[2] == "bessel"]
    spread = max(r[4] for r in ab) - min(r[4] for r in ab)
    notes = ["max error per model over all cases: " + ", ".join(
        f"{m} {v:.4f}" for m, v in per_model.items()),
        f"classes A, B, C (w = 2) give the same fit (spread of max error {spread:.1e}): the "
        "coherence depends on the spectrum's shape (w, band), not on its level",
        "the default closed form is bessel (Matern, one parameter w): with the 2D spectrum "
        "continued past the reporting band (n_outer = 8 n_max) it is the exact form up to "
        "the outer-edge term (n/n_outer)^w J0(2 pi b n_outer); edge-matern (4 parameters, "
        "the hard-band correction) adds no accuracy and is kept for n_outer = n_max only"]
    return Outcome(error=worst_default, tolerance=0.01,
                   error_label="max |fit - semi-analytical| of the default model "
                   "(bessel) over all classes and wavinesses",
                   tolerance_source="issue 13: bessel becomes the default closed form if it "
                   "fits within 0.01 (half of 1/sqrt(2 K) = 0.02 of a coherence estimated "
                   "from a measured pair with K = 1250 averages, Bendat & Piersol)",
                   figure=fname, notes=notes,
                   tables=[md_table(["class", "w", "model", "parameters (stderr)",
                                     "max error", "rms error"], rows)])


DESCRIPTIONS = ("identical", "independent", "isotropic", "surface", "fit")


@case("tracks-coherence", "Coherence of parallel tracks",
      "Coherent wheel tracks: ensemble coherence vs target for every description",
      "own Welch coherence, 1/3-octave band-averaged, of track pairs from `rs.tracks` "
      "(offsets +-0.915 m, b = 1.83 m)",
      "target coherence of the description: 1, 0, the semi-analytical isotropic coherence "
      "(itself verified to 1e-11 against quadrature in coherence-semi-analytical), or the "
      "fitted closed form; all band-averaged like the estimate")
def tracks_coherence(ctx: Context) -> Outcome:
    import matplotlib.pyplot as plt

    import roadsurf as rs

    tracks = require("roadsurf", "tracks")
    fit_coherence = require("roadsurf.coherence", "fit_coherence")
    coherence = require("roadsurf.coherence", "coherence")
    psd = rs.ISO8608("C")
    fit = fit_coherence(psd, b=[1.0, 1.83, 2.5])
    n_real = ctx.n(16, 64)
    length, dx, nps = 400.0, 0.05, 2048
    b = 1.83
    lo, hi = 0.03, 2.5
    nq = np.geomspace(lo, hi, 25)
    g_iso = _reference_coherence(psd, nq, b)
    fig, ax = plt.subplots(figsize=(6, 3.4))
    rows, worst = [], 0.0
    for i, desc in enumerate(DESCRIPTIONS):
        coh = fit if desc == "fit" else desc
        per = []  # per realisation: band S11, S22, S12, shape (3, n_bands)
        try:
            for s in range(n_real):
                t = tracks(psd, offsets=[-b / 2, b / 2], length=length, dx=dx, coherence=coh,
                           seed=5000 + s)
                n, X = welch_segments(t.z, dx, nps)
                spec = np.stack([np.mean(np.abs(X[0]) ** 2, axis=0),
                                 np.mean(np.abs(X[1]) ** 2, axis=0),
                                 np.mean((np.conj(X[0]) * X[1]).real, axis=0)])
                nb, band, _ = band_average(n, spec, lo, hi)
                per.append(band)
        except ValueError as exc:
            rows.append([desc, "-", "-", f"rejected: {exc}"])
            continue
        per = np.array(per)  # (n_real, 3, n_bands)

        def coh_of(p: np.ndarray) -> np.ndarray:
            tot = p.sum(axis=0)
            return tot[2] / np.sqrt(tot[0] * tot[1])

        g = coh_of(per)
        # delete-one jackknife standard error of the ratio estimator, over realisations
        jack = np.array([coh_of(np.delete(per, r, axis=0)) for r in range(n_real)])
        sig = np.sqrt((n_real - 1) / n_real * np.sum((jack - jack.mean(0)) ** 2, axis=0))
        # target: the band average of Gd * gamma over the band average of Gd, at the Welch
        # frequencies (a band value is not the value at the band centre)
        if desc == "identical":
            g_n = np.ones_like(n)
        elif desc == "independent":
            g_n = np.zeros_like(n)
        elif desc == "fit":
            g_n = fit(n, b)
        else:
            g_n = np.where(n <= psd.n_max, coherence(psd, np.minimum(n, psd.n_max), b), 0.0)
        _, tb, _ = band_average(n, np.stack([psd(n), psd(n) * g_n]), lo, hi)
        target = tb[1] / tb[0]
        err = np.abs(g - target)
        if desc == "identical":
            e_rel = float(err.max()) / 1e-9  # the same profile: coherence 1 to round-off
            zmax = float("nan")
        else:
            zmax = float(np.max(err / sig))
            e_rel = zmax / 5.0
        worst = max(worst, e_rel)
        rows.append([desc, float(err.max()), zmax, "ok" if e_rel <= 1 else "exceeds tolerance"])
        ax.semilogx(nb, g, "o-", ms=3, lw=0.8, color=f"C{i}", label=desc)
        ax.semilogx(nb, target, lw=1.5, color=f"C{i}", ls="--")
    ax.semilogx(nq, g_iso, "k:", lw=0.8)
    if not any(isinstance(r[1], float) for r in rows):
        raise NotRun("rs.tracks rejected every description: " + "; ".join(r[3] for r in rows))
    ax.set_xlabel("n, cycles/m")
    ax.set_ylabel("coherence")
    ax.set_title(f"{n_real} pairs x {length:g} m; dashed: targets", fontsize=9)
    ax.legend(fontsize=7)
    fname = ctx.savefig(fig, "tracks_coherence")
    t_s = tracks(psd, offsets=[-b / 2, b / 2], length=50.0, dx=dx, coherence="surface",
                 seed=5000)
    t_i = tracks(psd, offsets=[-b / 2, b / 2], length=50.0, dx=dx, coherence="isotropic",
                 seed=5000)
    notes = ["'surface' is paired with 'isotropic' (issue 13.4): its tracks are the wheel-path "
             "rows of rs.surface_strip, bit-identical to 'isotropic' (checked: "
             f"{bool(np.array_equal(t_s.z, t_i.z))}); at point contact the two descriptions "
             "coincide by construction, a 2D surface differs only through a finite tyre patch"]
    return Outcome(error=worst, tolerance=1.0, notes=notes,
                   error_label="max over descriptions and 1/3-octave bands in [0.03, 2.5] "
                   "cycles/m of |gamma_est - target| / (5 sigma) (identical: / 1e-9)",
                   tolerance_source="5 jackknife standard errors over the realisations (t "
                   "with 15 d.o.f.: p < 2e-4 per band); identical tracks must have coherence "
                   "1 to round-off",
                   figure=fname,
                   tables=[md_table(["description", "max abs error", "max |error|/sigma",
                                     "verdict"], rows)])
