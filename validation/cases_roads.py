"""Verification cases for road profiles and isotropic surfaces (ISO 8608, isotropy).

References are closed forms (the ISO 8608 variance ``Gd(n0) n0^w (n_min^(1-w) -
n_max^(1-w)) / (w - 1)``, the Bessel-K coherence of a power law) or estimators
written independently in :mod:`validation._stats`.
"""

from __future__ import annotations

import math

import numpy as np

from ._harness import Context, Outcome, case, md_table
from ._stats import band_average, coherence_std, welch_segments

CLASSES = "ABCDEFGH"


def _iso_variance(gd0: float, w: float, lo: float, hi: float, n0: float = 0.1) -> float:
    """Closed-form variance of ``gd0 (n/n0)^-w`` on ``[lo, hi]`` (m^2), written here."""
    if abs(w - 1.0) < 1e-12:
        return gd0 * n0 * math.log(hi / lo)
    return gd0 * n0**w * (lo ** (1 - w) - hi ** (1 - w)) / (w - 1)


@case("iso8608-variance", "Road profiles (ISO 8608)",
      "Variance of generated profiles, classes A-H",
      "ensemble mean of z^2 of `rs.profile` (FFT, random phase) for every ISO class",
      "closed-form band variance of the power law on [0.011, 2.83] cycles/m")
def iso_variance(ctx: Context) -> Outcome:
    import matplotlib.pyplot as plt

    import roadsurf as rs

    n_real = ctx.n(40, 400)
    rows, zs = [], []
    worst = 0.0
    for ci, c in enumerate(CLASSES):
        psd = rs.ISO8608(c)
        ref = _iso_variance(rs.ISO_CLASSES[c], 2.0, *rs.ISO_BAND)
        ms = np.array([np.mean(rs.profile(psd, length=200.0, dx=0.05,
                                          seed=np.random.SeedSequence([ci, s])).z ** 2)
                       for s in range(n_real)])
        est, se = ms.mean(), ms.std(ddof=1) / math.sqrt(n_real)
        rel, rel_se = est / ref - 1.0, se / ref
        worst = max(worst, abs(rel) / rel_se)
        rows.append([c, ref, est, rel, rel_se, abs(rel) / rel_se])
        zs.append((rel, rel_se))
    fig, ax = plt.subplots(figsize=(5.5, 3))
    r = np.array(zs)
    ax.errorbar(np.arange(8), 100 * r[:, 0], yerr=100 * 4 * r[:, 1], fmt="o", capsize=3,
                label="ensemble mean (bars: 4 standard errors)")
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xticks(np.arange(8), list(CLASSES))
    ax.set_xlabel("ISO 8608 class")
    ax.set_ylabel("variance error, %")
    ax.set_title(f"profile variance vs closed form ({n_real} profiles x 200 m per class)")
    ax.legend(fontsize=7)
    fname = ctx.savefig(fig, "iso8608_variance")
    table = md_table(["class", "closed form (m^2)", "ensemble mean (m^2)", "rel. error",
                      "std. error", "|error| / std. error"], rows)
    return Outcome(error=worst, tolerance=4.0, error_label="max over classes of |rel. error| / "
                   "standard error of the ensemble mean",
                   tolerance_source="4 standard errors of the ensemble mean (spread measured "
                   "over the realisations): a correct generator exceeds it with probability "
                   "< 1e-4 per class", figure=fname, tables=[table])


@case("iso8608-psd", "Road profiles (ISO 8608)",
      "Ensemble PSD of generated profiles (class C)",
      "1/3-octave Welch PSD (own estimator) of `rs.profile` vs Gd(n) over the band",
      "ISO 8608 Gd(n) = 256e-6 (n/0.1)^-2 m^3")
def iso_psd(ctx: Context) -> Outcome:
    import matplotlib.pyplot as plt

    import roadsurf as rs

    psd = rs.ISO8608("C")
    n_real = ctx.n(12, 120)
    est = []
    for s in range(n_real):
        p = rs.profile(psd, length=1000.0, dx=0.1, seed=s, amplitudes="rayleigh")
        n, X = welch_segments(p.z, p.dx, 4096)
        est.append(np.mean(np.abs(X[0]) ** 2, axis=0))
    est = np.array(est)  # (n_real, nf)
    lo, hi = 0.03, 2.5
    nb, band, counts = band_average(n, est, lo, hi)
    _, theo, _ = band_average(n, psd(n)[None, :], lo, hi)
    theo = theo[0]
    mean = band.mean(axis=0)
    rel = mean / theo - 1.0
    # relative standard error of a band mean: Welch with 50 % overlapping Hann segments has
    # K = n_seg / (1 + 2 c^2), c = 0.1667, independent averages per bin (Welch 1967), and the
    # Hann equivalent noise bandwidth of 1.5 bins makes adjacent bins correlated
    n_seg = 1 + (p.z.size - 4096) // 2048
    k_eff = n_real * n_seg / (1 + 2 * 0.1667**2)
    se_rel = np.sqrt(1.5 / (k_eff * counts))
    # Hann-window smoothing bias of an n^-2 spectrum: ~ 3 (sigma_w / n)^2 with the window's
    # spectral width sigma_w ~ 1 / segment length (409.6 m): < 1 % at n >= 0.03 cycles/m.
    bias = 3.0 * (1.0 / (4096 * 0.1) / nb) ** 2
    tol = 4.0 * se_rel + bias
    ratio = np.abs(rel) / tol
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.2))
    ax[0].loglog(n, est.mean(axis=0), lw=0.5, color="0.6", label="Welch, ensemble mean")
    ax[0].loglog(nb, mean, "o", ms=3, label="1/3-octave bands")
    nn = np.geomspace(*rs.ISO_BAND, 200)
    ax[0].loglog(nn, psd(nn), "k", lw=1, label="ISO 8608 class C")
    ax[0].set_xlabel("n, cycles/m")
    ax[0].set_ylabel("Gd, m^3")
    ax[0].legend(fontsize=7)
    ax[1].semilogx(nb, 100 * rel, "o-", ms=3, label="error")
    ax[1].fill_between(nb, -100 * tol, 100 * tol, alpha=0.2, label="tolerance")
    ax[1].set_xlabel("n, cycles/m")
    ax[1].set_ylabel("band PSD error, %")
    ax[1].legend(fontsize=7)
    fig.suptitle(f"{n_real} profiles x 1000 m, dx = 0.1 m, 4096-sample Hann segments", fontsize=9)
    fname = ctx.savefig(fig, "iso8608_psd")
    return Outcome(error=float(ratio.max()), tolerance=1.0,
                   error_label="max over 1/3-octave bands in [0.03, 2.5] cycles/m of "
                   "|rel. error| / band tolerance",
                   tolerance_source="band tolerance = 4 standard errors of the ensemble band "
                   "mean, sqrt(1.5 / (K bins)) with K Welch averages (overlap-corrected) "
                   "and the 1.5-bin Hann noise bandwidth, + Hann smoothing bias "
                   "3 (1/(T n))^2, T = 409.6 m",
                   figure=fname,
                   notes=[f"largest band error {100 * np.max(np.abs(rel)):.2f} % "
                          f"(n = {nb[np.argmax(np.abs(rel))]:.3g} cycles/m); "
                          f"{counts.min()}-{counts.max()} frequencies per band"])


@case("iso8608-classify", "Road profiles (ISO 8608)", "Classification A-H",
      "`rs.classify` on generated 500 m profiles of every class (3 seeds each)",
      "the class and Gd(n0) the profile was generated with")
def iso_classify(ctx: Context) -> Outcome:
    import matplotlib.pyplot as plt

    import roadsurf as rs

    seeds = ctx.n(3, 10)
    rows, errs = [], []
    fig, ax = plt.subplots(figsize=(5.5, 3))
    all_ok = True
    for ci, c in enumerate(CLASSES):
        psd = rs.ISO8608(c)
        for s in range(seeds):
            p = rs.profile(psd, length=500.0, dx=0.05, seed=np.random.SeedSequence([100 + ci, s]))
            cl = rs.classify(p.x, p.z)
            e = math.log(cl.gd0 / rs.ISO_CLASSES[c]) / math.log(4.0)
            errs.append(abs(e))
            ok = cl.road_class == c
            all_ok &= ok
            ax.plot(ci, cl.gd0, "o", ms=3, color="C0" if ok else "C3")
            rows.append([c, s, rs.ISO_CLASSES[c], cl.gd0, cl.w, cl.road_class,
                         "yes" if ok else "NO"])
    edges = 32e-6 * 4.0 ** np.arange(-1, 8)
    for e in edges:
        ax.axhline(e, color="0.8", lw=0.6)
    ax.set_yscale("log")
    ax.set_xticks(np.arange(8), list(CLASSES))
    ax.set_xlabel("generated class")
    ax.set_ylabel("estimated Gd(n0), m^3 (grey: class limits)")
    fname = ctx.savefig(fig, "iso8608_classify")
    n_ok = sum(r[-1] == "yes" for r in rows)
    table = md_table(["class", "seed", "Gd(n0) true", "Gd(n0) est.", "w est.", "class est.",
                      "correct"], rows)
    return Outcome(error=float(max(errs)), tolerance=0.5, passed=all_ok and max(errs) < 0.5,
                   error_label="max |log4(Gd0_est / Gd0_true)| (fraction of a class width)",
                   tolerance_source="0.5 = distance from a class value (geometric mean) to "
                   "its class boundary",
                   figure=fname, notes=[f"{n_ok} of {len(rows)} profiles classified correctly"],
                   tables=[table])


def _surface_spectra(ctx: Context, psd, n_real: int, length: float, width: float, dx: float,
                     nperseg: int):
    import roadsurf as rs

    s_auto, s_cross, ys = None, {}, None
    for s in range(n_real):
        surf = rs.surface(psd, length=length, width=width, dx=dx, seed=1000 + s)
        n, X = welch_segments(surf.z, dx, nperseg)
        ys = surf.y
        a = np.mean(np.abs(X) ** 2, axis=(0, 1))
        s_auto = a if s_auto is None else s_auto + a
        ny = X.shape[0]
        for k in range(1, ny):
            c = np.mean((np.conj(X[:-k]) * X[k:]).real, axis=(0, 1))
            s_cross[k] = c if k not in s_cross else s_cross[k] + c
    s_auto /= n_real
    for k in s_cross:
        s_cross[k] /= n_real
    n_seg = 1 + (round(length / dx) + 1 - nperseg) // (nperseg // 2)
    return n, s_auto, s_cross, float(ys[1] - ys[0]), n_seg


def _reference_coherence(psd, n: np.ndarray, b: float) -> np.ndarray:
    """Isotropic coherence by direct quadrature of the 2D spectrum (default outer band).

    ``S12 = 4 int_0^S S2r(sqrt(n^2 + m^2)) cos(2 pi m b) dm``, ``S = sqrt(n_outer^2 - n^2)``,
    with ``m = S (1 - u^2)`` to remove the inverse-square-root edge singularity of
    ``S2r`` at ``n_outer``; divided by the same integral at ``b = 0``. Uses only
    ``roadsurf.isotropic_spectrum`` (the 2D spectrum), not ``roadsurf.coherence``.
    """
    from scipy import integrate

    import roadsurf as rs

    iso = rs.isotropic_spectrum(psd)
    out = np.empty(n.shape)
    for i, nv in enumerate(n):
        S = math.sqrt(max(iso.n_outer**2 - nv**2, 0.0))

        def f(u: float, bb: float, nv=nv, S=S) -> float:
            m = S * (1.0 - u * u)
            return float(iso(np.array([math.hypot(nv, m)]))[0]) * math.cos(
                2 * math.pi * m * bb) * 2.0 * S * u

        num = integrate.quad(f, 0.0, 1.0, args=(b,), limit=4000, epsabs=0, epsrel=1e-9)[0]
        den = integrate.quad(f, 0.0, 1.0, args=(0.0,), limit=4000, epsabs=0, epsrel=1e-9)[0]
        out[i] = num / den
    return out


def _bessel_k(n: np.ndarray, b: float, w: float = 2.0) -> np.ndarray:
    """Matern / Bessel-K coherence of an unbounded power law (scipy.special, written here)."""
    from scipy import special

    x = 2 * math.pi * n * b
    nu = w / 2
    return 2 ** (1 - nu) / special.gamma(nu) * x**nu * special.kv(nu, x)


@case("isotropy-surface", "Isotropic 2D surfaces",
      "Line PSD and line-to-line coherence of 2D surfaces",
      "Welch PSD of every row and real coherence of row pairs b apart, of `rs.surface` (FFT; "
      "2D spectrum continued to n_outer = 8 n_max, band-limited along x)",
      "Gd(n) (class C) and the isotropic coherence by direct quadrature of S2r up to n_outer; "
      "the Bessel-K form x K1(x) of the unbounded power law shown for comparison")
def isotropy_surface(ctx: Context) -> Outcome:
    import matplotlib.pyplot as plt

    import roadsurf as rs

    psd = rs.ISO8608("C")
    n_real = ctx.n(12, 48)
    length, width, dx, nps = 200.0, 2.5, 0.05, 1024
    n, s_auto, s_cross, dy, n_seg = _surface_spectra(ctx, psd, n_real, length, width, dx, nps)
    lo, hi = 0.06, 2.5
    nb, band, counts = band_average(n, s_auto[None, :], lo, hi)
    _, theo, _ = band_average(n, psd(n)[None, :], lo, hi)
    rel_psd = band[0] / theo[0] - 1.0
    k_eff = n_real * n_seg / (1 + 2 * 0.1667**2)  # Hann 50 % overlap (Welch 1967)
    # PSD: rows of one surface are correlated, so count only realisations x segments;
    # per band the relative std is 1/sqrt(K * bins); 4 sigma + Hann bias 3/(T n)^2
    tol_psd = 4.0 * np.sqrt(1.5 / (k_eff * counts)) + 3.0 * (1.0 / (nps * dx) / nb) ** 2
    fig, ax = plt.subplots(1, 2, figsize=(9.5, 3.3))
    ax[0].semilogx(nb, 100 * rel_psd, "o-", ms=3, label="row PSD error")
    ax[0].fill_between(nb, -100 * tol_psd, 100 * tol_psd, alpha=0.2, label="tolerance")
    ax[0].set_xlabel("n, cycles/m")
    ax[0].set_ylabel("line PSD error, %")
    ax[0].legend(fontsize=7)
    worst = float(np.max(np.abs(rel_psd) / tol_psd))
    rows = []
    for b, col in ((0.5, "C0"), (1.0, "C1"), (1.85, "C2")):
        k = round(b / dy)
        bb = k * dy
        g_est = s_cross[k] / s_auto
        sel = (n >= lo) & (n <= hi)
        nn = n[sel]
        nq = np.geomspace(lo, hi, 30)
        g_ref_q = _reference_coherence(psd, nq, bb)
        g_ref = np.interp(np.log(nn), np.log(nq), g_ref_q)
        sig = coherence_std(g_ref, k_eff)
        z = np.abs(g_est[sel] - g_ref) / sig
        worst = max(worst, float(z.max()) / 4.5)
        gk = _bessel_k(nq, bb)
        rows.append([bb, float(np.max(np.abs(g_est[sel] - g_ref))), float(z.max()),
                     float(np.max(np.abs(gk - g_ref_q)))])
        ax[1].semilogx(nn, g_est[sel], lw=0.6, color=col, alpha=0.7)
        ax[1].semilogx(nq, g_ref_q, color=col, lw=1.5, label=f"b = {bb:.2f} m")
        ax[1].semilogx(nq, gk, color=col, ls=":", lw=1)
    ax[1].set_xlabel("n, cycles/m")
    ax[1].set_ylabel("coherence (not squared)")
    ax[1].set_title("thin: surfaces; thick: quadrature; dotted: x K1(x)", fontsize=8)
    ax[1].legend(fontsize=7)
    fname = ctx.savefig(fig, "isotropy_surface")
    table = md_table(["b (m)", "max |gamma_est - gamma_ref|", "max |error| / sigma",
                      "max |x K1(x) - gamma_ref| (outer-band effect)"], rows)
    return Outcome(error=worst, tolerance=1.0,
                   error_label="max of (band PSD error / PSD tolerance) and (coherence error / "
                   "4.5 sigma)",
                   tolerance_source="PSD: 4 sigma of the band mean (K = realisations x "
                   "segments) + Hann bias; coherence: 4.5 sigma pointwise, sigma = "
                   "(1 - gamma^2)/sqrt(2K) (Bendat & Piersol), conservative because the "
                   "row pairs of one surface are counted once",
                   figure=fname, tables=[table],
                   notes=[f"{n_real} surfaces {length:g} m x {width:g} m, dx = dy = {dx} m; "
                          f"largest band PSD error {100 * np.max(np.abs(rel_psd)):.2f} %",
                          "rows are lines along x of a surface band-limited along x only "
                          "(|k1| <= n_max, |k2| <= n_outer): exactly Gd on the band, with the "
                          "isotropic coherence, which decays to 0 (no return to 1 at n_max); "
                          "lines along y are not exactly ISO in the top octave"])


def _twin_study(erd: str, approach: float, samples: int):
    """A study whose ``measured-fit`` description is the twin of the pair in ``erd``."""
    from vbi_backends.study import Study

    return Study.from_dict({
        "study": {"name": "twin", "seed": 2024, "samples": samples},
        "grid": {"speeds": [20.0], "descriptions": ["measured-fit", "measured"],
                 "backends": ["planar"]},
        "road": {"class": "C", "dx": 0.1, "approach": approach, "measured": erd},
        "bridge": {"type": "beam", "spans": [20.0], "EI": 3.0e10, "mass_per_length": 15000.0,
                   "n_elements": 10},
        "vehicle": {"type": "h20_44"}})


def _twin_checks(psd, m, twins: np.ndarray, dx: float, b: float, src_len: float,
                 src_nperseg: int) -> tuple[list[list], dict]:
    """Band PSD / coherence, IRI and HRI of the twin ensemble vs the source (see the case)."""
    import roadsurf as rs
    from roadsurf.iri import expected_hri, expected_iri, iri_std

    n_tw, _, nx = twins.shape
    nps = 4096
    n, X = welch_segments(twins.reshape(-1, nx), dx, nps)
    X = X.reshape(n_tw, 2, -1, n.size)
    s11 = np.mean(np.abs(X[:, 0]) ** 2, axis=(0, 1))
    s22 = np.mean(np.abs(X[:, 1]) ** 2, axis=(0, 1))
    s12 = np.mean((np.conj(X[:, 0]) * X[:, 1]).real, axis=(0, 1))
    lo, hi = 0.05, 2.5
    nb, band, counts = band_average(n, np.stack([0.5 * (s11 + s22), s12]), lo, hi)
    _, theo, _ = band_average(n, psd(n)[None, :], lo, hi)
    # PSD: twin band mean vs source Gd. Two independent errors: the twin ensemble's
    # (K_t = n_tw * segments overlap-corrected averages, 1.5-bin Hann bandwidth, the two
    # lines counted once: they are coherent) and the one measured pair's (K_s averages of
    # segments src_nperseg long, bins of width 1/(src_nperseg dx)); + Hann bias of both.
    k_t = n_tw * (1 + (nx - nps) // (nps // 2)) / (1 + 2 * 0.1667**2)
    k_s = (1 + (int(src_len / dx) + 1 - src_nperseg) // (src_nperseg // 2)) / (1 + 2 * 0.1667**2)
    counts_s = np.maximum(counts * src_nperseg / nps, 1.0)
    se = np.sqrt(1.5 / (k_t * counts) + 1.5 / (k_s * counts_s))
    bias = 3.0 * (1.0 / (nps * dx) / nb) ** 2 + 3.0 * (1.0 / (src_nperseg * dx) / nb) ** 2
    rel_psd = band[0] / theo[0] - 1.0
    tol_psd = 4.0 * se + bias
    # coherence: twin ensemble vs the source's isotropic coherence (own quadrature);
    # errors: the twin estimate (coherence_std with K_t * bins) and the fit's parameter
    # uncertainty (gamma at w +- stderr), + 0.0012 (Bessel vs exact isotropic form)
    gam = band[1] / band[0]
    ref = _reference_coherence(psd, nb, b)
    w, sw = m.coherence.values["w"], m.coherence.stderr["w"] or 0.0
    dfit = 0.5 * np.abs(_bessel_k(nb, b, w + sw) - _bessel_k(nb, b, w - sw))
    se_coh = np.array([coherence_std(g, k_t * c) for g, c in zip(ref, counts)])
    tol_coh = 4.0 * np.sqrt(se_coh**2 + dfit**2) + 0.0012
    err_coh = gam - ref
    # IRI / HRI: twin ensemble mean (line 0 / the pair, one value per twin) vs the
    # source's expected values; errors: the ensemble's standard error and the spread of
    # the one measured pair's spectrum level, taken as the IRI spread of one line of
    # the source length (iri_std: the same slope variance, estimated from the same data)
    iri_t = np.array([rs.iri(z[0], dx) for z in twins])
    hri_t = np.array([rs.iri(0.5 * (z[0] + z[1]), dx) for z in twins])
    e_iri = expected_iri(psd, dx)

    def g_avg(nn):
        return psd(nn) * 0.5 * (1.0 + np.interp(nn, nb, ref, left=1.0, right=ref[-1]))

    g_avg.band = psd.band
    e_hri = expected_hri(psd, b, lambda nn, bb: rs.coherence(psd, nn, bb), dx)
    rows, data = [], {}
    for name, vals, e, s_src in (
            ("IRI", iri_t, e_iri, iri_std(psd, src_len, dx)),
            ("HRI", hri_t, e_hri, iri_std(g_avg, src_len, dx))):
        se_i = math.hypot(vals.std(ddof=1) / math.sqrt(vals.size), s_src)
        rows.append([name, e, vals.mean(), vals.mean() - e, 4 * se_i,
                     abs(vals.mean() - e) / (4 * se_i)])
        data[name] = (e, float(vals.mean()), 4 * se_i)
    data.update(nb=nb, rel_psd=rel_psd, tol_psd=tol_psd, gam=gam, ref=ref, tol_coh=tol_coh,
                err_coh=err_coh, iri_t=iri_t, hri_t=hri_t)
    return rows, data


@case("measured-twin", "Measured two-track roads",
      "Measured pair -> ERD -> study 'measured-fit' twin",
      "a long class C isotropic pair (b = 1.83 m) written as ERD, read by a study "
      "(`[road] measured`), analysed (tabulated PSD, fitted Bessel coherence) and "
      "re-generated by `road_for` (description 'measured-fit'): ensemble PSD, coherence, "
      "IRI and HRI of the twins (own Welch estimator, rs.iri)",
      "the source: ISO 8608 Gd(n), the isotropic coherence by quadrature of the 2D "
      "spectrum, expected_iri / expected_hri of the source spectrum")
def measured_twin(ctx: Context) -> Outcome:
    import tempfile
    from pathlib import Path

    import matplotlib.pyplot as plt

    import roadsurf as rs
    from vbi_backends import builders
    from vbi_backends.study.simulation import measured_road, road_for

    psd, dx, b = rs.ISO8608("C"), 0.1, 1.83
    src_len, n_tw = float(ctx.n(4000, 20000)), ctx.n(16, 100)
    src = rs.tracks(psd, [-b / 2, b / 2], src_len, dx, coherence="isotropic", seed=808)
    with tempfile.TemporaryDirectory() as tmp:
        erd = str(Path(tmp) / "pair.erd")
        src.save(erd)
        st = _twin_study(erd, 1000.0, n_tw)
        m = measured_road(st)
        bridge = builders.build_bridge(st.bridge)
        tasks = [t for t in st.tasks() if t.description == "measured-fit"]
        twins = np.array([road_for(st, t, bridge).z for t in tasks])
        # 'measured' is the file's lines, each minus its least-squares line
        meas = road_for(st, st.tasks()[1], bridge).z
        same = bool(np.max(np.abs(np.diff(meas - src.z[:, :meas.shape[1]], 2, axis=1))) < 1e-12
                    and np.max(np.abs(meas.mean(axis=1))) < 1e-12)
    rows, d = _twin_checks(psd, m, twins, dx, b, src_len, m.nperseg)
    r_psd = float(np.max(np.abs(d["rel_psd"]) / d["tol_psd"]))
    r_coh = float(np.max(np.abs(d["err_coh"]) / d["tol_coh"]))
    r_iri = max(r[-1] for r in rows)
    fig, ax = plt.subplots(1, 3, figsize=(11, 3.2))
    nb = d["nb"]
    ax[0].semilogx(nb, 100 * d["rel_psd"], "o-", ms=3, label="twin band PSD error")
    ax[0].fill_between(nb, -100 * d["tol_psd"], 100 * d["tol_psd"], alpha=0.2, label="band")
    ax[0].set_xlabel("n, cycles/m")
    ax[0].set_ylabel("PSD error vs source, %")
    ax[0].legend(fontsize=7)
    ax[1].semilogx(nb, d["ref"], "k", lw=1, label="source (isotropic, quadrature)")
    ax[1].semilogx(nb, d["gam"], "o", ms=3, label="twin ensemble")
    ax[1].fill_between(nb, d["ref"] - d["tol_coh"], d["ref"] + d["tol_coh"], alpha=0.2,
                       label="band")
    ax[1].set_xlabel("n, cycles/m")
    ax[1].set_ylabel(f"coherence, b = {b} m")
    ax[1].legend(fontsize=7)
    ax[2].hist(d["iri_t"], bins=12, alpha=0.6, label="twin IRI (line 0)")
    ax[2].hist(d["hri_t"], bins=12, alpha=0.6, label="twin HRI")
    for name, c in (("IRI", "C0"), ("HRI", "C1")):
        ax[2].axvline(d[name][0], color=c, lw=1.5)
    ax[2].set_xlabel("m/km (lines: source expected)")
    ax[2].legend(fontsize=7)
    fig.suptitle(f"source pair {src_len:g} m (ERD), {n_tw} twins x ~1 km, dx = {dx} m",
                 fontsize=9)
    fname = ctx.savefig(fig, "measured_twin")
    table = md_table(["index", "source expected (m/km)", "twin mean (m/km)", "error",
                      "band (4 se)", "|error| / band"], rows)
    notes = [f"measured pair: class {m.classification[0].road_class}/"
             f"{m.classification[1].road_class}, IRI {m.iri[0]:.3f}/{m.iri[1]:.3f} m/km, "
             f"HRI {m.hri:.3f} m/km, fitted Bessel w = {m.coherence.values['w']:.3f} "
             f"(source w = 2), content band [{m.psd.band[0]:.4g}, {m.psd.band[1]:.4g}] "
             "cycles/m",
             f"max |PSD error| / band {r_psd:.2f}, max |coherence error| / band {r_coh:.2f}, "
             f"max |IRI/HRI error| / band {r_iri:.2f}",
             "'measured' description = the file's lines (detrended): "
             f"{'yes' if same else 'NO'}"]
    return Outcome(error=max(r_psd, r_coh, r_iri), tolerance=1.0, passed=same and max(
        r_psd, r_coh, r_iri) <= 1.0,
        error_label="max over PSD bands [0.05, 2.5] cycles/m, coherence bands, IRI and "
        "HRI of |twin - source| / band",
        tolerance_source="bands: 4 standard errors combining the twin ensemble's estimator "
        "error and the one measured pair's (PSD: sqrt(1.5/(K bins)) per band for both, + "
        "Hann bias 3 (1/(T n))^2; coherence: (1-gamma^2)/sqrt(2 K bins) and the fit's "
        "stderr(w), + 0.0012 Bessel form; IRI/HRI: ensemble standard error and iri_std of "
        "the source length)",
        figure=fname, notes=notes, tables=[table])
