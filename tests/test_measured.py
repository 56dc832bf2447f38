"""Measured left/right pairs into studies: analysis, the two descriptions, the study keys.

Reference values come from outside the code under test: the source spectrum and the
semi-analytical isotropic coherence of the pair's generator, and the closed-form
ensemble IRI/HRI of roadsurf.iri.expected_iri / expected_hri.
"""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest

import roadsurf as rs
from roadsurf.iri import expected_hri, expected_iri, iri_std
from vbi_backends import builders
from vbi_backends.study import Study, StudyError
from vbi_backends.study.plan import road_length
from vbi_backends.study.simulation import road_for

PSD = rs.ISO8608("C")
OFFSETS = [-0.915, 0.915]       # the H20-44's wheel paths at lane offset 0


def pair(length: float = 1000.0, dx: float = 0.1, seed: int = 3, offsets=OFFSETS):
    return rs.tracks(PSD, offsets, length, dx, coherence="isotropic", seed=seed)


@pytest.fixture(scope="module")
def analysed():
    t = pair(2000.0)
    return t, rs.analyse_measured(t)


def test_measured_psd_follows_the_source_within_welch_statistics(analysed):
    t, m = analysed
    # content band: from 4 Welch bins to the source's n_max (the cliff rule), not to
    # 0.8 Nyquist = 4 cycles/m; the Hann main lobe (+-2 Welch bins of 1/(nperseg dx))
    # leaks more than 1e-3 of the band's level, so up to 2 bins beyond n_max
    df = 1.0 / (m.nperseg * t.dx)
    assert PSD.n_max - df < m.psd.band[1] <= PSD.n_max + 2.01 * df
    assert m.psd.band[0] <= 4.5 * df
    # a 1/3-octave band average of B bins of 2 lines with K Welch averages each has a
    # relative standard error <= 1/sqrt(2 K) (B = 1, neighbouring bins correlated);
    # K >= 15: 4 sigma = 0.73 at worst, and far smaller at high n (many bins)
    n = np.geomspace(0.1, 2.5, 12)
    rel = m.psd(n) / PSD(n) - 1.0
    k = 2 * (t.nx // m.nperseg) - 1
    assert np.all(np.abs(rel) < 4.0 / math.sqrt(2 * k)), rel
    assert np.all(np.abs(rel[n > 1.0]) < 0.1), rel   # >= 30 bins per band: < 4 % sigma


def test_measured_coherence_fit_matches_the_isotropic_coherence(analysed):
    _, m = analysed
    sep = OFFSETS[1] - OFFSETS[0]
    assert m.separation == pytest.approx(sep)
    n = np.geomspace(0.1, 2.5, 30)
    truth = rs.coherence(PSD, n, sep)
    # Welch sigma of one point is ~1/sqrt(2K) = 0.13 (K ~ 30): the weighted fit over
    # ~500 points pins the one-parameter curve to a few hundredths
    assert np.max(np.abs(m.coherence(n, sep) - truth)) < 0.06
    # the fit's own errors are the estimator scatter, not the model error: its rms
    # equals the rms Welch sigma of its points within 30 %
    sig = 1.0 / m.coherence.weights
    assert m.coherence.rms_error == pytest.approx(float(np.sqrt(np.mean(sig**2))), rel=0.3)


def test_measured_iri_hri_and_class(analysed):
    t, m = analysed
    assert [c.road_class for c in m.classification] == ["C", "C"]
    # the IRI of one 2 km line scatters about the ensemble mean by iri_std(2 km);
    # 4 sigma
    e, s = expected_iri(PSD, t.dx), iri_std(PSD, 2000.0, t.dx)
    assert np.all(np.abs(m.iri - e) < 4 * s), (m.iri, e, s)
    np.testing.assert_allclose(m.iri, rs.iri(t))
    eh = expected_hri(PSD, OFFSETS[1] - OFFSETS[0],
                      lambda n, b: rs.coherence(PSD, n, b), t.dx)
    assert m.hri == pytest.approx(eh, rel=0.15)   # HRI spread ~ IRI spread (~4 %), 4 sigma
    assert m.mri == pytest.approx(float(np.mean(m.iri)))


def test_default_fit_range_with_a_band_limited_pair_is_why_it_failed():
    """Diagnosis of the reported 0.88 / 0.61 errors: the fit's default range.

    fit_coherence(measured=...) fits up to 0.8 Nyquist; a synthesised pair has no
    power above its n_max, where the Welch coherence is that of the window leakage
    (far from the true 0). Restricted to the content band, the same data fit within
    the estimator scatter (this is what analyse_measured does).
    """
    t = pair(1000.0)
    est = t.estimate_coherence(0, 1)
    above = est.n > 1.2 * PSD.n_max
    assert np.mean(est.gamma[above]) > 0.3          # leakage coherence, not 0
    fit = rs.fit_coherence(b=1.83, measured=(t.x, t.z[0], t.z[1]), n=[0.02, PSD.n_max])
    sig = 1.0 / fit.weights
    assert fit.rms_error < 1.3 * float(np.sqrt(np.mean(sig**2)))


def test_fit_coherence_default_range_stays_within_welch_scatter():
    t = pair(1000.0)
    fit = rs.fit_coherence(b=1.83, measured=(t.x, t.z[0], t.z[1]))
    sig = 1.0 / fit.weights
    assert fit.rms_error < 1.3 * float(np.sqrt(np.mean(sig**2)))


@pytest.fixture(scope="module")
def ensemble():
    """12 independent 4 km isotropic pairs (the coherence fit's bias is O(1/K), K ~ 15,
    whatever the length: the mean of 12 fits resolves it)."""
    return [pair(4000.0, seed=100 + s) for s in range(12)]


def _mean_w(ws):
    ws = np.asarray(ws)
    return ws.mean(), ws.std(ddof=1) / math.sqrt(ws.size)


W_TRUE = 2.0   # fit_coherence(PSD, b) of the semi-analytical coherence gives w = 2.000


def test_measured_coherence_fit_is_unbiased(ensemble):
    # model-weighted refit: the ensemble mean of w within 3 standard errors of the truth
    w, se = _mean_w([rs.analyse_measured(t).coherence.values["w"] for t in ensemble])
    assert abs(w - W_TRUE) < 3 * se, (w, se)


def test_fit_coherence_measured_is_unbiased(ensemble):
    ws = [rs.fit_coherence(b=1.83, measured=(t.x, t.z[0], t.z[1]), n=[0.011, 2.83]
                           ).values["w"] for t in ensemble]
    w, se = _mean_w(ws)
    assert abs(w - W_TRUE) < 3 * se, (w, se)


# -- lines under the wheel paths ---------------------------------------------------

def test_measured_lines_by_offsets_or_by_the_two_path_rule():
    t = pair(100.0)
    # offsets within the tolerance: each path gets its nearest line
    got = builders.measured_lines(t, [-0.9, 0.9], 50.0)
    assert got.x[0] == 0.0 and got.x[-1] >= 50.0 and got.x[-2] < 50.0
    nx = got.nx
    # each line minus its least-squares line (numpy.polyfit, independent of the code)
    ref = np.array([zi[:nx] - np.polyval(np.polyfit(got.x, zi[:nx], 1), got.x) for zi in t.z])
    np.testing.assert_allclose(got.z, ref, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(got.y, [-0.9, 0.9])
    # grade, datum and cross-fall in the file do not change the road
    tilted = rs.Tracks(x=t.x + 7.0, y=t.y, z=t.z + np.array([[100.0], [100.1]]) + 0.02 * t.x)
    np.testing.assert_allclose(builders.measured_lines(tilted, [-0.9, 0.9], 50.0).z, ref,
                               rtol=0, atol=1e-11)
    # mirrored file offsets: matched by offset, so the lines swap
    flip = rs.Tracks(x=t.x, y=t.y, z=t.z[::-1])  # Tracks keep y increasing: swap the rows
    np.testing.assert_array_equal(builders.measured_lines(flip, [-0.9, 0.9], 50.0).z,
                                  got.z[::-1])
    # two other paths: the lines in lateral order (smaller y under the smaller path),
    # whatever the order of the file's channels
    wide = builders.measured_lines(flip, [-1.2, 1.2], 50.0)
    np.testing.assert_array_equal(wide.z, got.z[::-1])
    np.testing.assert_array_equal(wide.y, [-1.2, 1.2])
    with pytest.raises(ValueError, match="wheel paths"):
        builders.measured_lines(t, [-2.0, -0.9, 0.9], 50.0)
    with pytest.raises(ValueError, match="measured road is 100 m long"):
        builders.measured_lines(t, [-0.9, 0.9], 150.0)


def test_read_measured_refuses_a_single_line_and_a_missing_file(tmp_path):
    rs.profile(PSD, 50.0, 0.1, seed=1).save(tmp_path / "one.csv")
    with pytest.raises(ValueError, match=r"\[road\] measured: .*2 lines"):
        builders.read_measured(tmp_path / "one.csv")
    with pytest.raises(ValueError, match="not found"):
        builders.read_measured(tmp_path / "none.erd")


def test_analyse_measured_refuses_a_short_pair():
    with pytest.raises(ValueError, match="1/3-octave bands"):
        rs.analyse_measured(pair(3.0))


# -- studies -----------------------------------------------------------------------

BASE = {
    "study": {"name": "meas", "seed": 7, "samples": 2},
    "grid": {"speeds": [15.0, 20.0], "descriptions": ["measured", "measured-fit", "isotropic"],
             "backends": ["planar"]},
    "road": {"class": "C", "dx": 0.1, "approach": 10.0, "measured": "pair.erd"},
    "bridge": {"type": "beam", "spans": [20.0], "EI": 3.0e10, "mass_per_length": 15000.0,
               "n_elements": 10, "damping": 0.02},
    "vehicle": {"type": "h20_44"},
}


@pytest.fixture()
def study_dir(tmp_path):
    pair(400.0, seed=11).save(tmp_path / "pair.erd")
    return tmp_path


def study(base_dir, **tables) -> Study:
    d = copy.deepcopy(BASE)
    for k, v in tables.items():
        d[k] = {**d[k], **v}
    return Study.from_dict(d, base_dir=base_dir)


def test_study_measured_roads(study_dir):
    st = study(study_dir)
    br = builders.build_bridge(st.bridge)
    roads = {t.key: road_for(st, t, br) for t in st.tasks()}
    src = rs.read_road(study_dir / "pair.erd")
    m0 = roads["0|15.0|measured|planar"]
    assert m0.x[-1] >= road_length(st, br)
    np.testing.assert_array_equal(m0.z, builders.measured_lines(   # the file itself
        src, [-0.915, 0.915], road_length(st, br)).z)
    # (detrended: the file minus a straight line per line)
    assert np.max(np.abs(np.diff(m0.z - src.z[:, :m0.nx], 2, axis=1))) < 1e-15
    for t in st.tasks():                       # one road for every sample and speed
        if t.description == "measured":
            np.testing.assert_array_equal(roads[t.key].z, m0.z)
    f0, f1 = roads["0|15.0|measured-fit|planar"], roads["1|15.0|measured-fit|planar"]
    np.testing.assert_array_equal(roads["0|20.0|measured-fit|planar"].z, f0.z)   # paired
    assert not np.array_equal(f0.z, f1.z)
    m = builders.measured_road(study_dir / "pair.erd")
    ref = rs.tracks(m.psd, [-0.915, 0.915], road_length(st, br), 0.1, coherence=m.coherence,
                    seed=np.random.SeedSequence(7, spawn_key=(0,)))
    np.testing.assert_array_equal(f0.z, ref.z)


def test_study_measured_file_is_in_the_fingerprint(study_dir):
    st = study(study_dir)
    assert "road.measured" in st.inputs_dict()["files"]
    before = st.fingerprint
    pair(400.0, seed=12).save(study_dir / "pair.erd")
    assert study(study_dir).fingerprint != before


def test_study_measured_keys_are_checked(study_dir):
    with pytest.raises(StudyError, match="samples must be 1"):
        study(study_dir, grid={"descriptions": ["measured"]})
    one = study(study_dir, grid={"descriptions": ["measured"]}, study={"samples": 1})
    with pytest.raises(StudyError, match="samples must be 1"):     # vbi study --samples 3
        one.with_overrides(samples=3)
    with pytest.raises(StudyError, match=r"needs \[road\] measured"):
        d = copy.deepcopy(BASE)
        del d["road"]["measured"]
        Study.from_dict(d, base_dir=study_dir)
    with pytest.raises(StudyError, match="not found"):
        study(study_dir, road={"measured": "other.erd"})
    with pytest.raises(StudyError, match="measured_offsets"):
        study(study_dir, road={"measured_offsets": [0.0]})


def test_foreign_erd_needs_offsets(study_dir):
    from roadsurf.erd import write_erd

    t = pair(400.0, seed=11)
    write_erd(study_dir / "foreign.erd", t.z, t.dx)        # no offsets in the header
    with pytest.raises(StudyError, match="measured_offsets"):
        study(study_dir, road={"measured": "foreign.erd"})
    st = study(study_dir, road={"measured": "foreign.erd", "measured_offsets": [-0.9, 0.9]})
    br = builders.build_bridge(st.bridge)
    road = road_for(st, st.tasks()[0], br)
    np.testing.assert_allclose(road.z, builders.measured_lines(t, [-0.9, 0.9],
                               road.x[-1]).z, rtol=0, atol=1e-15)


def test_check_models_refuses_a_too_short_measured_road(tmp_path):
    from vbi_backends.study.simulation import check_models

    pair(30.0, seed=1).save(tmp_path / "pair.erd")
    st = study(tmp_path)
    with pytest.raises(StudyError, match="measured road is 30 m long"):
        check_models(st)


def test_measured_task_runs_and_repeats_across_samples(study_dir):
    from vbi_backends.study import simulate_task

    st = study(study_dir, grid={"descriptions": ["measured", "measured-fit"],
                                "speeds": [20.0]})
    res = {t.key: simulate_task(st, t) for t in st.tasks()}
    a, b = res["0|20.0|measured|planar"], res["1|20.0|measured|planar"]
    assert a == b                              # one road: every sample the same result
    assert a["daf_deflection"] > 1.0
    assert res["0|20.0|measured-fit|planar"] != res["1|20.0|measured-fit|planar"]


# -- vbi measured --------------------------------------------------------------------

def test_vbi_measured_prints_the_analysis_and_writes_study_inputs(tmp_path, capsys):
    from vbi_backends.cli import main

    t = pair(400.0, seed=11)
    t.save(tmp_path / "pair.erd")
    fit, spec = tmp_path / "fit.json", tmp_path / "psd.json"
    assert main(["measured", str(tmp_path / "pair.erd"), "--fit", str(fit),
                 "--psd", str(spec)]) == 0
    out = capsys.readouterr().out
    m = rs.analyse_measured(rs.read_road(tmp_path / "pair.erd"))
    assert f"HRI {m.hri:.4f} m/km" in out and "class C" in out
    assert rs.CoherenceFit.from_json(fit.read_text()).values == m.coherence.values
    psd = rs.psd_from_dict(json.loads(spec.read_text()))
    n = np.geomspace(*m.psd.band, 20)
    np.testing.assert_allclose(psd(n), m.psd(n), rtol=1e-12)


def test_vbi_measured_bad_input_exits_2_without_files(tmp_path, capsys):
    from roadsurf.erd import write_erd
    from vbi_backends.cli import main

    t = pair(400.0, seed=11)
    write_erd(tmp_path / "foreign.erd", t.z, t.dx)
    fit = tmp_path / "fit.json"
    assert main(["measured", str(tmp_path / "foreign.erd"), "--fit", str(fit)]) == 2
    err = capsys.readouterr().err
    assert "offsets" in err and len(err.strip().splitlines()) == 1
    assert main(["measured", str(tmp_path / "foreign.erd"), "--offsets", "-0.9", "0.9",
                 "--fit", str(tmp_path / "fit.txt")]) == 2
    assert not fit.exists() and not (tmp_path / "fit.txt").exists()
    assert main(["measured", str(tmp_path / "foreign.erd"), "--offsets", "-0.9", "0.9",
                 "--fit", str(fit)]) == 0
    assert fit.exists()


def test_check_models_refuses_a_dx_above_the_measured_nyquist(tmp_path):
    from vbi_backends.study.simulation import check_models

    # content to 0.8 Nyquist of dx = 0.05 m (ISO band to 10 cycles/m): 8 cycles/m
    rs.tracks(rs.ISO8608("C", n_max=10.0), OFFSETS, 400.0, 0.05, seed=2).save(
        tmp_path / "pair.erd")
    with pytest.raises(StudyError, match="Nyquist of the measured band"):
        check_models(study(tmp_path, road={"dx": 0.1}))
    check_models(study(tmp_path, road={"dx": 0.05}))
