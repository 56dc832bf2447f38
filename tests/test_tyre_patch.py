"""The tyre contact patch (length x width), tyre envelopment end to end, dual tyres.

References are computed here, outside the code under test: dense trapezoidal
quadrature of the road, the closed-form moving average of a sinusoid, and the
patch-averaged PSD from Gauss-Legendre quadrature of the isotropic cross-PSD
``rs.cross_psd``.
"""

from __future__ import annotations

import math
import types
import warnings

import numpy as np
import pytest

import roadsurf as rs
import vbi_backends as vbi
from vbi_backends.contact import lateral_weights, road_elevation
from vbi_backends.study import Study, run_study

PSD = rs.ISO8608("C")
BACKENDS = ("coupled-fem", "modal", "planar", "vertical")


def surface(seed: int = 3):
    """A seeded isotropic surface 40 m x 2.6 m (lines 0.05 m apart, randomization)."""
    return rs.surface(PSD, 40.0, 2.6, 0.02, dy=0.05, seed=seed, method="randomization")


def strip(seed: int, offsets, length: float, dx: float):
    """Isotropic-coherent tracks at ``offsets`` (exact cross-spectral matrix)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # near-singular coherence repaired
        return rs.tracks(PSD, offsets, length, dx, coherence="isotropic", seed=seed)


def dense_patch_mean(road, x: float, y: float, length: float, width: float) -> float:
    """Reference patch average: a 401 x 401 trapezoidal rule on the bilinear interpolant."""
    xs = np.linspace(x - length / 2, x + length / 2, 401)
    ys = np.linspace(y - width / 2, y + width / 2, 401)
    lines = np.array([np.interp(xs, road.x, zk) for zk in road.z])       # (n_lines, 401)
    grid = np.array([np.interp(ys, road.y, lines[:, i]) for i in range(xs.size)])
    return float(np.trapezoid(np.trapezoid(grid, ys, axis=1), xs) / (length * width))


# ---- the patch average of the road ----------------------------------------------------
def test_zero_patch_equals_the_line():
    road = surface()
    x = np.linspace(2.0, 30.0, 57)
    j = 20
    z, dz = road_elevation(road, (), x, np.full(x.size, road.y[j]), 0.0, 0.0)
    np.testing.assert_allclose(z, np.interp(x, road.x, road.z[j]), rtol=0, atol=1e-15)
    np.testing.assert_allclose(dz, np.interp(x, road.x, np.gradient(road.z[j], road.x)),
                               rtol=0, atol=1e-13)
    # and a vanishing patch converges to it (first order in the patch size: the lateral
    # interpolant is linear; 1e-6 m -> |dz| * 1e-6 / 2 ~ 1e-8 m)
    zs, _ = road_elevation(road, (), x, np.full(x.size, road.y[j]), 1e-6, 1e-6)
    np.testing.assert_allclose(zs, z, rtol=0, atol=1e-8)


def test_patch_average_matches_dense_quadrature():
    road = surface()
    cases = [(10.0, 0.0, 0.254, 0.508), (17.33, 0.412, 0.3, 0.2), (25.0, -1.0, 0.1, 0.6)]
    for x, y, L, W in cases:
        z, _ = road_elevation(road, (), np.array([x]), np.array([y]), L, W)
        # exact for the bilinear interpolant vs the 401^2 trapezoid rule: O(h^2) error
        # (h = L/400) on a profile whose curvature is ~ z_rms (2 pi 2.83)^2: < 1e-7 m
        assert z[0] == pytest.approx(dense_patch_mean(road, x, y, L, W), abs=2e-7)


def test_patch_over_many_lines_is_the_weighted_sum_of_single_line_readings():
    # road_elevation reads the lateral-weighted line once (linearity); the reference reads
    # every line as a one-line road and sums with the public lateral_weights: equal to
    # round-off. A patch mean is a difference of the line's antiderivative F (|F| <= x_max
    # max|z|) over L, so its round-off is ~ eps |F| / L; the tolerance is 16x that
    road = surface(seed=11)
    x = np.linspace(3.0, 35.0, 801)
    for y, L, W in [(0.412, 0.254, 0.508), (-0.915, 0.3, 0.2), (1.0, 0.0, 0.35)]:
        z, dz = road_elevation(road, (), x, np.full(x.size, y), L, W)
        wts = lateral_weights(road.y, y, W)
        assert np.count_nonzero(wts) >= 4
        zr, dzr = np.zeros(x.size), np.zeros(x.size)
        for k in np.flatnonzero(wts):
            one = types.SimpleNamespace(x=road.x, z=road.z[k])
            a, b = road_elevation(one, (), x, np.zeros(x.size), L, 0.0)
            zr += wts[k] * a
            dzr += wts[k] * b
        zmax = np.max(np.abs(road.z))
        eps = np.finfo(float).eps
        tol = 16 * eps * (x.max() * zmax / L if L > 0 else zmax)
        np.testing.assert_allclose(z, zr, rtol=0, atol=tol)
        # slopes: differences of z over L, or np.gradient's over the road's dx (L = 0)
        dtol = 16 * eps * 2 * zmax / (L if L > 0 else np.min(np.diff(road.x)))
        np.testing.assert_allclose(dz, dzr, rtol=0, atol=dtol)


def test_wide_patch_on_a_laterally_uniform_road_is_the_longitudinal_average():
    base = surface()
    z0 = base.z[0]
    flat = rs.Tracks(x=base.x, y=base.y, z=np.tile(z0, (base.y.size, 1)))
    x = np.linspace(3.0, 35.0, 33)
    L = 0.254
    z, dz = road_elevation(flat, (), x, np.full(x.size, 0.3), L, 0.9)
    ref = []
    for xi in x:
        s = np.linspace(xi - L / 2, xi + L / 2, 2001)
        ref.append(np.trapezoid(np.interp(s, base.x, z0), s) / L)
    # 2001-point trapezoid of a piecewise-linear function: error (L/2000)^2 / 12 * |z''|
    np.testing.assert_allclose(z, ref, rtol=0, atol=1e-9)
    # slope: the same moving average of the interpolated point slope (np.gradient), so
    # that a vanishing patch reads the point (tests/test_road_features.py); the same
    # 2001-point trapezoid, error (L/2000)^2 / 12 * |g''| with |g''| ~ slope (2 pi 2.83)^2
    g0 = np.gradient(z0, base.x)
    gref = [np.trapezoid(np.interp(np.linspace(xi - L / 2, xi + L / 2, 2001), base.x, g0),
                         np.linspace(xi - L / 2, xi + L / 2, 2001)) / L for xi in x]
    np.testing.assert_allclose(dz, gref, rtol=0, atol=1e-7)


def test_lateral_weights_rule():
    ry = np.array([-0.915, 0.915])
    # lines farther apart than the patch: the line at the contact point
    np.testing.assert_allclose(lateral_weights(ry, 0.915, 0.5), [0.0, 1.0])
    # an even strip, patch centred on a line and spanning 4 intervals: trapezoid weights
    ry = np.arange(-5, 6) * 0.1
    w = lateral_weights(ry, 0.0, 0.4)
    np.testing.assert_allclose(w[3:8], [0.125, 0.25, 0.25, 0.25, 0.125])
    assert w.sum() == pytest.approx(1.0)


BANDS = [(0.1, 0.4), (0.4, 1.0), (1.0, 1.6), (1.6, 2.6)]


def band_ratios(roads, L: float, W: float):
    """Per road: the patch-read PSD over the line-read PSD at y = 0, summed per band of
    :data:`BANDS` (paired: estimator bias and most of the sampling scatter cancel).
    Returns the Welch frequencies and the ratios, shape (n_roads, n_bands)."""
    ratios = []
    for tr in roads:
        x = tr.x[(tr.x > 1.0) & (tr.x < 419.0)]
        zp, _ = road_elevation(tr, (), x, np.zeros_like(x), L, W)
        zl, _ = road_elevation(tr, (), x, np.zeros_like(x), 0.0, 0.0)
        n, gp = rs.estimate_psd(x, zp, nperseg=4096)
        _, gl = rs.estimate_psd(x, zl, nperseg=4096)
        ratios.append([gp[(n >= a) & (n < c)].sum() / gl[(n >= a) & (n < c)].sum()
                       for a, c in BANDS])
    return n, np.array(ratios)


def closed_patch_ratio(nn, L: float, W: float, n_gl: int) -> float:
    """The band ratio of the closed form sinc^2(pi n L) (2 / W^2) int_0^W (W - b) S12 db
    over Gd (Gauss-Legendre with ``n_gl`` nodes on ``rs.cross_psd``)."""
    u, wq = np.polynomial.legendre.leggauss(n_gl)
    b = 0.5 * W * (u + 1)
    wb = 0.5 * W * wq
    s12 = rs.cross_psd(PSD, nn[:, None], b[None, :])
    lat = (2 / W**2) * np.sum((W - b) * s12 * wb, axis=1)
    return float(np.sum(np.sinc(nn * L) ** 2 * lat) / np.sum(PSD(nn)))


def test_patch_averaged_psd_matches_its_closed_form():
    """G_patch(n) = sinc^2(pi n L) (2 / W^2) int_0^W (W - b) S12(n, b) db (isotropic)."""
    L, W = 0.254, 0.508
    offs = np.linspace(-W / 2, W / 2, 11)
    n, ratios = band_ratios([strip(seed, offs, 420.0, 0.02) for seed in range(12)], L, W)
    for k, (a, c) in enumerate(BANDS):
        closed = closed_patch_ratio(n[(n >= a) & (n < c)], L, W, 24)
        sem = ratios[:, k].std(ddof=1) / math.sqrt(len(ratios))
        # 4 standard errors of the 12-seed mean + the discretisation bias: linear
        # interpolation in x ((pi n dx)^2 / 3 in amplitude: 1.7 % in power at 2.6
        # cycles/m) and across the 11 lines (the trapezoid vs the continuum: 0.7 %)
        assert ratios[:, k].mean() == pytest.approx(closed, abs=4 * sem + 0.025 * closed), \
            (a, c, ratios[:, k].mean(), closed, sem)
    # the top band is visibly filtered (the patch matters)
    assert ratios[:, -1].mean() < 0.3


def test_bump_under_a_patch_is_its_exact_moving_average():
    for shape in ("cosine", "rectangular"):
        bump = vbi.Bump(x=5.0, height=0.02, length=0.1, shape=shape, y_min=-0.1, y_max=10.0)
        x = np.linspace(4.7, 5.3, 13)
        z, _ = road_elevation(None, [bump], x, np.zeros_like(x), 0.4, 0.4)
        ref = []
        for xi in x:
            s = np.linspace(xi - 0.2, xi + 0.2, 40001)
            ref.append(np.trapezoid(bump.elevation(s)[0], s) / 0.4)
        # 40001 points over 0.4 m: the rectangular steps cost <= 2 h / 0.4 = 1e-4 relative;
        # 3/8 of the patch width lies inside [y_min, y_max] -> the factor 0.75
        np.testing.assert_allclose(z, 0.75 * np.array(ref), rtol=0, atol=2e-4 * 0.02)


# ---- envelopment / patch end to end ---------------------------------------------------
def narrow_deck():
    return vbi.bridges.slab(20.0, 2.5, 0.6, E=3.5e10, nu=0.0, density=2500.0, mesh=(16, 4),
                            damping=0.02)


def harmonic_road(x0: float, amplitude: float = 0.003, wavelength: float = 1.5):
    x = np.arange(x0, 60.0, 0.02)
    return types.SimpleNamespace(x=x, z=amplitude * np.sin(2 * math.pi * x / wavelength))


@pytest.mark.parametrize("backend", BACKENDS)
def test_envelopment_runs_end_to_end_and_scales_a_harmonic_road(backend):
    """Regression (issue 13, 3): any envelopment > 0 failed in a normal run. The moving
    average of sin(2 pi x / lambda) over Lc is sinc(Lc / lambda) times it, and the run is
    linear (no lift-off), so the road part of every response scales by that factor."""
    veh = vbi.vehicles.h20_44()
    lc, lam = 0.25, 1.5
    kw = dict(bridge=narrow_deck(), vehicle=veh, speed=15.0, approach=8.0, dt=1e-3)
    sm = vbi.simulate(vbi.Scenario(**kw), backend)
    pt = vbi.simulate(vbi.Scenario(road=harmonic_road(0.0, wavelength=lam), **kw), backend)
    env_sc = vbi.Scenario(road=harmonic_road(-lc / 2, wavelength=lam), envelopment=lc, **kw)
    assert env_sc.road_extent()[0] == pytest.approx(-lc / 2)
    env = vbi.simulate(env_sc, backend)
    assert pt.in_contact.all() and env.in_contact.all()
    s = math.sin(math.pi * lc / lam) / (math.pi * lc / lam)
    d_pt = pt.contact_force - sm.contact_force
    d_env = env.contact_force - sm.contact_force
    # linear interpolation of the 0.02 m samples: (k dx)^2 / 8 = 1.4e-3 of the road
    # amplitude (the roads start at different x, so the sample grids differ)
    np.testing.assert_allclose(d_env, s * d_pt, rtol=0, atol=3e-3 * np.max(np.abs(d_pt)))
    np.testing.assert_allclose(env.displacement - sm.displacement,
                               s * (pt.displacement - sm.displacement), rtol=0,
                               atol=3e-3 * np.max(np.abs(pt.displacement - sm.displacement)))
    # the road too short for the patch behind the rearmost wheel: a clear error up front
    with pytest.raises(ValueError, match=r"tyre\s+patch"):
        vbi.Scenario(road=harmonic_road(0.0), envelopment=lc, **kw)


def test_planar_lumped_wheel_reads_the_mean_of_the_3d_patches():
    road = surface()
    veh = vbi.vehicles.h20_44(dual_tyres=True)
    br = vbi.bridges.beam(spans=[10.0], EI=1e10, mass_per_length=1e4, n_elements=10)
    kw = dict(bridge=br, passes=[vbi.VehiclePass(veh, 10.0, 0.1, start=0.2)], road=road,
              approach=8.0)
    sc = vbi.Scenario(tyre_patch="vehicle", **kw)
    t = np.linspace(0.0, 1.5, 31)
    z3, r3 = sc.wheel_road(sc.passes[0], veh, t)
    z2, r2 = sc.wheel_road(sc.passes[0], veh.planar(), t)
    np.testing.assert_allclose(z2[:, 0], z3[:, :2].mean(axis=1), rtol=0, atol=1e-15)
    np.testing.assert_allclose(z2[:, 1], z3[:, 2:].mean(axis=1), rtol=0, atol=1e-15)
    np.testing.assert_allclose(r2[:, 1], r3[:, 2:].mean(axis=1), rtol=0, atol=1e-13)
    # each dual tyre reads its own line: the two tyres of a side differ
    assert np.max(np.abs(z3[:, 2] - z3[:, 3])) > 1e-4
    # a (0, 0) patch is the point contact, bit for bit
    p0 = vbi.Scenario(tyre_patch=(0.0, 0.0), **kw)
    pp = vbi.Scenario(**kw)
    np.testing.assert_array_equal(p0.wheel_road(p0.passes[0], veh, t)[0],
                                  pp.wheel_road(pp.passes[0], veh, t)[0])


def test_tyre_patch_bad_input():
    br = vbi.bridges.beam(spans=[10.0], EI=1e10, mass_per_length=1e4, n_elements=10)
    veh = vbi.vehicles.h20_44()
    for bad in ("wide", (0.2,), (0.2, -0.1), (math.nan, 0.2)):
        with pytest.raises(ValueError, match="tyre_patch"):
            vbi.Scenario(bridge=br, vehicle=veh, speed=10.0, tyre_patch=bad)
    with pytest.raises(ValueError, match="envelopment"):
        vbi.Scenario(bridge=br, vehicle=veh, speed=10.0, tyre_patch="vehicle",
                     envelopment=0.2)


STUDY = {
    "study": {"name": "envelopment", "seed": 5, "samples": 1},
    "grid": {"speeds": [20.0], "descriptions": ["isotropic"], "backends": list(BACKENDS)},
    "road": {"class": "C", "dx": 0.05, "approach": 10.0},
    "bridge": {"type": "beam", "spans": [20.0], "EI": 3.0e10, "mass_per_length": 15000.0,
               "n_elements": 10, "damping": 0.02},
    "vehicle": {"type": "h20_44"},
    "scenario": {"envelopment": 0.25},
    "outputs": {"quantities": ["daf_deflection", "dlc"]},
}


def test_a_study_with_envelopment_runs_every_task(tmp_path):
    """Regression (issue 13, 3): a study with envelopment = 0.25 failed every task."""
    res = run_study(Study.from_dict(STUDY), tmp_path / "env", workers=1, progress=False,
                    figures=False)
    assert res.n_ok == 4
    text = (tmp_path / "env" / "metrics.csv").read_text()
    assert "nan" not in text.lower()


# ---- dual tyres -------------------------------------------------------------------------
def test_dual_tyres_of_the_h20_44():
    single = vbi.vehicles.h20_44()
    dual = vbi.vehicles.h20_44(dual_tyres=True)
    assert dual.n_wheels == 6
    np.testing.assert_allclose(sorted(dual.wheel_y[2:]),
                               [-0.915 - 0.1524, -0.915 + 0.1524, 0.915 - 0.1524,
                                0.915 + 0.1524])
    p_s, p_d = single.static_wheel_loads(), dual.static_wheel_loads()
    assert p_d.sum() == pytest.approx(p_s.sum(), rel=1e-12)
    # each side's two tyres share its load (kt / 2 each, symmetric about the wheel line)
    assert p_d[2] + p_d[3] == pytest.approx(p_s[2], rel=1e-9)
    # the pitch-plane model is unchanged (the tyres of an axle sum to the same kt)
    np.testing.assert_allclose(dual.planar().eigenfrequencies(),
                               single.planar().eigenfrequencies(), rtol=1e-12)
    assert dual.patch_width[2] == pytest.approx(0.2032)
    assert single.patch_width.tolist() == [0.254, 0.254, 0.508, 0.508]
    with pytest.raises(ValueError, match="dual"):
        vbi.vehicles.load("quarter_car", dual_tyres=True)


# ---- the patch width on line-based roads (vbi_backends.patch) --------------------------
def _quad_transfer(n: float, width: float) -> float:
    """Independent reference of H_W(n): adaptive QUADPACK over b of rs.coherence."""
    from scipy import integrate

    def f(b: float) -> float:
        return (2 / width) * (1 - b / width) * (float(rs.coherence(PSD, n, b)) if b > 0
                                                else 1.0)

    return integrate.quad(f, 0.0, width, epsabs=1e-12, epsrel=1e-10, limit=200)[0]


def test_lateral_transfer_matches_an_adaptive_quadrature():
    from vbi_backends.patch import lateral_transfer

    for width in (0.2032, 0.254, 0.508):
        for n in (0.02, 0.3, 1.0, 2.0, 2.7):
            ref = _quad_transfer(n, width)
            # 32-node Gauss-Legendre in b and a cubic spline in log n over 64+ nodes:
            # measured <= 2e-8; 1e-6 leaves room for QUADPACK's own 1e-10 relative error
            assert lateral_transfer(PSD, n, width) == pytest.approx(ref, abs=1e-6), (width, n)
    # the transfer is a lateral AVERAGE of coherences: 1 at W = 0, decreasing in W
    n = np.linspace(0.05, 2.8, 40)
    assert np.all(lateral_transfer(PSD, n, 0.0) == 1.0)
    assert np.all(np.diff(np.vstack([lateral_transfer(PSD, n, w)
                                     for w in (0.1, 0.3, 0.6)]), axis=0) < 0)


def test_line_patch_psd_matches_the_lateral_quadrature():
    """One isotropic wheel-path line read through a patch (L, W): its PSD over the line's
    is sinc^2(pi n L) (2 / W^2) int_0^W (W - b) S12(n, b) db / Gd(n), the same closed form
    the surface's patch is verified against (test_patch_averaged_psd_matches_its_closed_form)."""
    L, W = 0.254, 0.508
    roads = [rs.tracks(PSD, [0.0, 1.83], 420.0, 0.02, coherence="isotropic", seed=seed)
             for seed in range(8)]
    n, ratios = band_ratios(roads, L, W)
    for k, (a, c) in enumerate(BANDS):
        closed = closed_patch_ratio(n[(n >= a) & (n < c)], L, W, 48)
        sem = ratios[:, k].std(ddof=1) / math.sqrt(len(ratios))
        # paired ratio of one line filtered by a deterministic transfer: the scatter is
        # the Welch leakage of the filter's slope across a bin (4 SE), plus the linear
        # interpolation bias in x ((pi n dx)^2 / 3 in amplitude: 1.7 % in power at 2.6
        # cycles/m); no lateral discretisation (the transfer is exact in b)
        assert ratios[:, k].mean() == pytest.approx(closed, abs=4 * sem + 0.02 * closed), \
            (a, c, ratios[:, k].mean(), closed, sem)
    assert ratios[:, -1].mean() < 0.3            # the width filters the top band


def test_line_patch_width_to_zero_is_the_line():
    tr = rs.tracks(PSD, [-0.915, 0.915], 60.0, 0.05, coherence="isotropic", seed=5)
    x = np.linspace(2.0, 55.0, 300)
    for y in tr.y:
        z0, _ = road_elevation(tr, (), x, np.full(x.size, y), 0.254, 0.0)
        # H_W - 1 = O((n W)^2): at W = 1e-4 m and n <= 2.83 cycles/m, ~1e-6 of the
        # line's amplitude (z_rms ~ 4 mm): 1e-8 m
        zs, _ = road_elevation(tr, (), x, np.full(x.size, y), 0.254, 1e-4)
        np.testing.assert_allclose(zs, z0, rtol=0, atol=1e-8)
        # a real width changes the reading (the width is read on lines)
        zw, _ = road_elevation(tr, (), x, np.full(x.size, y), 0.254, 0.508)
        assert np.std(zw - z0) > 0.02 * np.std(z0)


def test_line_patch_does_not_touch_a_surface_strip_or_a_road_without_spectrum():
    strip_road = rs.surface_strip(PSD, [-0.915, 0.915], 60.0, 0.05, half_width=0.254,
                                  dy=0.05, seed=2)
    assert strip_road.psd is not None
    bare = types.SimpleNamespace(x=strip_road.x, y=strip_road.y, z=strip_road.z)
    x = np.linspace(2.0, 55.0, 300)
    for y, W in [(0.915, 0.508), (-0.915, 0.254)]:
        z, _ = road_elevation(strip_road, (), x, np.full(x.size, y), 0.254, W)
        zb, _ = road_elevation(bare, (), x, np.full(x.size, y), 0.254, W)
        # the same code path (lines across the patch, no spectrum used): round-off only
        np.testing.assert_allclose(z, zb, rtol=0, atol=1e-15)
    # two lines without a spectrum (a measured pair): the width needs lateral data
    tr = rs.tracks(PSD, [-0.915, 0.915], 60.0, 0.05, coherence="isotropic", seed=5)
    bare = types.SimpleNamespace(x=tr.x, y=tr.y, z=tr.z)
    z0, _ = road_elevation(bare, (), x, np.full(x.size, 0.915), 0.254, 0.0)
    zw, _ = road_elevation(bare, (), x, np.full(x.size, 0.915), 0.254, 0.508)
    np.testing.assert_allclose(zw, z0, rtol=0, atol=1e-15)


def test_study_tyre_models_read_one_road_and_the_fit_is_paired_with_isotropic():
    from vbi_backends.study import plan
    from vbi_backends.study import simulation as sim

    d = {"study": {"name": "ty", "seed": 4, "samples": 2},
         "grid": {"speeds": [15.0], "descriptions": ["isotropic", "surface", "fit",
                                                      "fit:exp-power"],
                  "backends": ["planar"], "tyres": ["point", "vehicle"]},
         "road": {"class": "C"},
         "bridge": {"type": "beam", "spans": [20.0], "n_elements": 10},
         "vehicle": {"type": "h20_44"}}
    st = Study.from_dict(d)
    br = plan.study_bridge(st)
    tasks = {(t.sample, t.description, t.tyre): t for t in st.tasks()}
    for desc in st.descriptions:
        a = sim.road_for(st, tasks[(0, desc, "point")], br)
        b = sim.road_for(st, tasks[(0, desc, "vehicle")], br)
        assert a is b                     # one road per sample for every tyre model
        # the road starts at the study's frame lead, before the longest patch's rear
        # edge (half 0.127 m), for every tyre model
        assert a.x[0] == -plan.ROAD_LEAD and plan.ROAD_LEAD >= 0.127
    iso = sim.road_for(st, tasks[(0, "isotropic", "point")], br)
    for desc, model in (("fit", "fit:bessel"), ("fit:exp-power", "fit:exp-power")):
        fit = sim.road_for(st, tasks[(0, desc, "point")], br)
        assert fit.coherence == model
        # same noise: track 0 is the same line (roadsurf's pairing contract)
        np.testing.assert_array_equal(fit.z[0], iso.z[0])
        assert fit.meta["coherence_fit"]["b"] == pytest.approx([1.83])
    # each task's scenario carries its tyre model
    sc = sim._scenario(st, tasks[(0, "isotropic", "vehicle")], iso)
    assert sc.tyre_patch == "vehicle"
    assert sim._scenario(st, tasks[(0, "isotropic", "point")], iso).tyre_patch == "point"


def test_a_study_without_tyres_equals_its_one_tyre_model_as_a_dimension():
    """An old study file ([scenario] tyre_patch, no [grid] tyres) and the same study with
    that one tyre model as the dimension run the same crossings: metrics equal to
    round-off (the same road, scenario and solver; 1e-12 relative)."""
    from vbi_backends.study import simulation as sim

    base = {"study": {"name": "one", "seed": 9, "samples": 1},
            "grid": {"speeds": [20.0], "descriptions": ["isotropic", "surface"],
                     "backends": ["planar"]},
            "road": {"class": "C"},
            "bridge": {"type": "beam", "spans": [20.0], "n_elements": 10},
            "vehicle": {"type": "h20_44"}}
    old = Study.from_dict({**base, "scenario": {"tyre_patch": "vehicle"}})
    new = Study.from_dict({**base, "grid": {**base["grid"], "tyres": ["vehicle"]}})
    a = sim.run_simulations(old, old.tasks())
    b = sim.run_simulations(new, new.tasks())
    assert [t.key for t in new.tasks()] == [t.key + "|vehicle" for t in old.tasks()]
    for ma, mb in zip(a, b):
        assert ma.keys() == mb.keys()
        for k in ma:
            assert mb[k] == pytest.approx(ma[k], rel=1e-12, nan_ok=True), k
