"""Random traffic: drawn frequencies, weights and gaps against their tables (seeded,
tolerances 4 standard errors of the estimators), reproducibility per sample, and the
gross-weight scaling rule against an independent eigen-solution."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg as sla

import vbi_backends as vbi
from vbi_backends.traffic import Traffic, platoon, scale_vehicle

TABLE = {
    "count": 4,
    "gap": {"distribution": "exponential", "mean": 30.0},
    "types": [
        {"vehicle": "tractor_3s2", "probability": 0.6,
         "gross_weight": {"distribution": "normal", "mean": 300e3, "cov": 0.15}},
        {"vehicle": "h20_44", "probability": 0.3,
         "gross_weight": {"distribution": "lognormal", "mean": 180e3, "cov": 0.25}},
        {"vehicle": "hs20_44", "probability": 0.1},
    ],
}
N_SAMPLES = 1500            # x 4 vehicles = 6000 draws


@pytest.fixture(scope="module")
def drawn():
    tr = Traffic.from_dict(TABLE)
    return [v for i in range(N_SAMPLES) for v in tr.draw(2026, i)]


def test_type_frequencies_match_the_probabilities(drawn):
    n = len(drawn)
    for name, p in (("tractor_3s2", 0.6), ("h20_44", 0.3), ("hs20_44", 0.1)):
        f = sum(v.vehicle == name for v in drawn) / n
        assert abs(f - p) < 4 * math.sqrt(p * (1 - p) / n), (name, f)


def test_gross_weights_match_their_distributions(drawn):
    w = np.array([v.gross_weight for v in drawn if v.vehicle == "tractor_3s2"])
    # normal(300 kN, 45 kN) truncated at 0 (truncation ~ 1e-11): mean and std
    assert abs(w.mean() - 300e3) < 4 * 45e3 / math.sqrt(w.size)
    assert abs(w.std(ddof=1) - 45e3) < 4 * 45e3 / math.sqrt(2 * (w.size - 1))
    w = np.log([v.gross_weight for v in drawn if v.vehicle == "h20_44"])
    s2 = math.log1p(0.25 ** 2)                     # lognormal with mean 180 kN, cov 0.25
    assert abs(w.mean() - (math.log(180e3) - s2 / 2)) < 4 * math.sqrt(s2 / w.size)
    assert abs(w.var(ddof=1) - s2) < 4 * s2 * math.sqrt(2 / (w.size - 1))
    assert all(v.gross_weight is None for v in drawn if v.vehicle == "hs20_44")


def test_gaps_are_exponential_and_the_leader_has_none(drawn):
    gaps = np.array([v.gap for k, v in enumerate(drawn) if k % 4])
    assert all(v.gap == 0.0 for v in drawn[::4])
    assert abs(gaps.mean() - 30.0) < 4 * 30.0 / math.sqrt(gaps.size)
    # exponential: P(gap > mean) = exp(-1)
    p = math.exp(-1)
    assert abs(np.mean(gaps > 30.0) - p) < 4 * math.sqrt(p * (1 - p) / gaps.size)


def test_same_sample_same_traffic_and_a_stream_of_its_own():
    tr = Traffic.from_dict(TABLE)
    assert tr.draw(7, 3) == tr.draw(7, 3)
    assert tr.draw(7, 3) != tr.draw(7, 4) and tr.draw(7, 3) != tr.draw(8, 3)
    road = np.random.default_rng(np.random.SeedSequence(7, spawn_key=(3,))).random(4)
    assert not np.allclose(tr.rng(7, 3).random(4), road)


def test_wim_table_is_bootstrapped_row_by_row(tmp_path):
    rows = [("h20_44", 150e3, 12.0), ("tractor_3s2", 350e3, 40.0), ("h20_44", 200e3, 25.0)]
    f = tmp_path / "wim.csv"
    f.write_text("type,gross_weight,spacing\n" + "".join(f"{a},{b},{c}\n" for a, b, c in rows))
    tr = Traffic.from_dict({"count": 2, "wim": "wim.csv"}, base_dir=tmp_path)
    drawn = [tr.draw(1, i)[1] for i in range(3000)]          # the followers: row + spacing
    pairs = {(v.vehicle, v.gross_weight, v.gap) for v in drawn}
    assert pairs == set(rows)
    n = len(drawn)
    for r in rows:
        f_r = sum((v.vehicle, v.gross_weight, v.gap) == r for v in drawn) / n
        assert abs(f_r - 1 / 3) < 4 * math.sqrt(2 / 9 / n)


def _frequencies(veh):
    # on rigid ground: body stiffness plus the tyres (W maps DOFs to wheel displacements)
    k = veh.K + veh.W.T @ np.diag(veh.kt) @ veh.W
    w = sla.eigh(k, veh.M, eigvals_only=True)
    return np.sqrt(np.abs(w)) / (2 * np.pi)


@pytest.mark.parametrize("name", ["h20_44", "tractor_3s2"])
def test_scaling_keeps_frequencies_and_scales_wheel_loads(name):
    veh = vbi.vehicles.load(name) if name != "h20_44" else vbi.vehicles.h20_44()
    w0 = veh.mass * 9.81
    heavy = scale_vehicle(veh, 1.37 * w0)
    assert heavy.mass == pytest.approx(1.37 * veh.mass, rel=1e-12)
    np.testing.assert_allclose(heavy.static_wheel_loads(), 1.37 * veh.static_wheel_loads(),
                               rtol=1e-10)
    # generalized eigenproblem of the scaled matrices, solved independently of the model
    np.testing.assert_allclose(_frequencies(heavy), _frequencies(veh), rtol=1e-9)
    np.testing.assert_allclose(heavy.static_deflection(), veh.static_deflection(),
                               rtol=1e-9, atol=1e-12)


def test_platoon_places_the_vehicles_at_the_drawn_gaps():
    tr = Traffic.from_dict(TABLE)
    cars = platoon(tr, 5, 2)
    drawn = tr.draw(5, 2)
    assert cars[-1][1] == 0.0
    for k in range(len(cars) - 1):
        (_, s_ahead), (behind, s_behind) = cars[k], cars[k + 1]
        assert s_ahead - (s_behind + behind.length) == pytest.approx(drawn[k + 1].gap)
    for (veh, _), d in zip(cars, drawn):
        if d.gross_weight is not None:
            assert veh.mass * 9.81 == pytest.approx(d.gross_weight, rel=1e-12)


@pytest.mark.parametrize("change, match", [
    ({"types": [{"vehicle": "h20_44", "probability": 0.7}]}, "sum to 1"),
    ({"types": [{"vehicle": "bus", "probability": 1.0}]}, "unknown vehicle 'bus'"),
    ({"types": [{"vehicle": "h20_44", "probability": 1.0,
                 "gross_weight": {"distribution": "normal", "mean": 1e5, "std": 1,
                                  "cov": 0.1}}]}, "exactly one of 'std' or 'cov'"),
    ({"gap": {"distribution": "weibull", "mean": 3.0}}, "distribution must be one of"),
    ({"gap": {"distribution": "uniform", "low": 5.0, "high": 2.0}}, "high must be > low"),
    ({"count": 0}, "count"),
    ({"lanes": 2}, "unknown key"),
    ({"wim": "x.csv"}, "exactly one of 'types'"),
])
def test_bad_traffic_names_the_key(change, match):
    with pytest.raises(ValueError, match=match):
        Traffic.from_dict({**TABLE, **change})


# ---------------------------------------------------------------------------------------
# [traffic] in a study
# ---------------------------------------------------------------------------------------

STUDY = {
    "study": {"name": "traffic", "seed": 9, "samples": 3},
    "grid": {"speeds": [15.0, 25.0], "descriptions": ["isotropic"], "backends": ["vertical"]},
    "road": {"class": "B", "dx": 0.1},
    "bridge": {"type": "beam", "spans": [30.0], "n_elements": 12, "damping": 0.02},
    "traffic": {"count": 2, "gap": {"distribution": "uniform", "low": 8.0, "high": 20.0},
                "types": [{"vehicle": "tractor_3s2", "probability": 0.5,
                           "gross_weight": {"distribution": "normal", "mean": 300e3,
                                            "cov": 0.1}},
                          {"vehicle": "h20_44", "probability": 0.5}]},
}


def test_study_traffic_is_drawn_per_sample_and_shared_by_its_tasks():
    from vbi_backends.study import Study, simulate_task
    from vbi_backends.study.plan import study_bridge
    from vbi_backends.study.simulation import _scenario, road_for

    st = Study.from_dict(STUDY)
    tr = Traffic.from_dict(STUDY["traffic"])
    br = study_bridge(st)
    for s in range(st.samples):
        drawn = tr.draw(st.seed, s)
        tasks = [t for t in st.tasks() if t.sample == s]
        roads = [road_for(st, t, br) for t in tasks]
        for t, road in zip(tasks, roads):
            sc = _scenario(st, t, road)                   # the Scenario checks coverage
            assert [p.vehicle.name.split(" at ")[0] for p in sc.passes] == [
                vbi.vehicles.load(d.vehicle).name if d.vehicle != "h20_44"
                else vbi.vehicles.h20_44().name for d in drawn]
            for p, d in zip(sc.passes, drawn):
                if d.gross_weight is not None:
                    assert p.vehicle.mass * 9.81 == pytest.approx(d.gross_weight, rel=1e-12)
            ahead, behind = sc.passes
            assert ahead.start - (behind.start + behind.vehicle.length) == pytest.approx(
                drawn[1].gap, rel=1e-12)
        for r in roads[1:]:                                # one road per sample
            np.testing.assert_array_equal(r.z, roads[0].z)
    m = simulate_task(st, st.tasks()[0])
    assert 0.5 < m["daf_deflection"] < 2.0


def test_study_fingerprint_covers_the_traffic_and_its_wim_file(tmp_path):
    import copy

    from vbi_backends.study import Study, StudyError

    fp = Study.from_dict(STUDY).fingerprint
    d = copy.deepcopy(STUDY)
    d["traffic"]["gap"]["high"] = 25.0
    assert Study.from_dict(d).fingerprint != fp
    f = tmp_path / "wim.csv"
    f.write_text("type,gross_weight,spacing\nh20_44,150000,12\n")
    d["traffic"] = {"count": 2, "wim": "wim.csv"}
    fp_wim = Study.from_dict(d, base_dir=tmp_path).fingerprint
    f.write_text("type,gross_weight,spacing\nh20_44,160000,12\n")
    assert Study.from_dict(d, base_dir=tmp_path).fingerprint != fp_wim
    d["vehicle"] = {"type": "h20_44"}
    with pytest.raises(StudyError, match="exactly one of"):
        Study.from_dict(d, base_dir=tmp_path)
    d.pop("vehicle")
    d["traffic"]["types"] = []
    with pytest.raises(StudyError, match="exactly one of 'types'"):
        Study.from_dict(d, base_dir=tmp_path)
