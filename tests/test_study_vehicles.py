"""Vehicles, vehicle groups and lane offsets as study grid dimensions.

Roads are paired across vehicles and lanes: each task's road is drawn for its own
vehicles' wheel paths from the sample's random numbers (common random numbers); summary
differences across vehicles / lanes are the textbook paired Student-t statistics
recomputed here from ``metrics.csv``.
"""

from __future__ import annotations

import copy
import shutil

import numpy as np
import pytest
from scipy import stats

from vbi_backends.study import Study, StudyError, read_metrics, run_study
from vbi_backends.study.plan import road_paths, study_approach, study_bridge
from vbi_backends.study.simulation import _scenario, road_for
from vbi_backends.study.summary import metrics_table, read_csv, summarize
from vbi_backends.vehicles import library

GRID = {
    "study": {"name": "vehicles", "seed": 5, "samples": 3},
    "grid": {"speeds": [20.0], "descriptions": ["isotropic"], "backends": ["vertical"],
             "vehicles": ["h20_44", "platoon"], "lane_offsets": [0.0, 1.83]},
    "vehicle_groups": {"platoon": [{"type": "h20_44", "start": 12.0},
                                   {"type": "hs20_44", "start": 0.0}]},
    "road": {"class": "C", "dx": 0.1},
    "bridge": {"type": "slab", "length": 20.0, "width": 9.0, "thickness": 0.8,
               "mesh": [10, 4], "damping": 0.02},
}


def grid(**changes) -> Study:
    d = copy.deepcopy(GRID)
    for k, v in changes.items():
        d[k] = v
    return Study.from_dict(d)


def test_grid_of_vehicle_entries_and_lanes():
    st = grid()
    assert st.n_tasks == 3 * 1 * 1 * 1 * 2 * 2 == len(st.tasks())
    t = st.tasks()[3]
    assert t.index == (0, 0, 0, 0, 1, 1) and (t.vehicle, t.lane) == ("platoon", 1.83)
    assert t.key == "0|20.0|isotropic|vertical|platoon|1.83"
    tabs = st.vehicle_tables(t)
    assert [tb["lane_offset"] for tb in tabs] == [1.83, 1.83]
    assert [tb["start"] for tb in tabs] == [12.0, 0.0]
    assert len({task.key for task in st.tasks()}) == st.n_tasks
    sc = _scenario(st, t, None)
    assert [p.lane_offset for p in sc.passes] == [1.83, 1.83]
    assert [p.vehicle.name for p in sc.passes] == ["H20-44", "HS20-44"]


def test_library_names_and_vehicle_files_resolve(tmp_path):
    src = library.__file__.replace("library.py", "data/flm4_lorry2.toml")
    shutil.copy(src, tmp_path / "my_lorry.toml")
    d = copy.deepcopy(GRID)
    d["grid"]["vehicles"] = ["tractor_3s2", "my_lorry.toml"]
    d.pop("vehicle_groups")
    st = Study.from_dict(d, base_dir=tmp_path)
    assert st.vehicle_sets[0][1] == ({"type": "load", "name_or_path": "tractor_3s2"},)
    assert st.vehicle_sets[1][1] == ({"file": "my_lorry.toml"},)
    fp = st.fingerprint
    (tmp_path / "my_lorry.toml").write_text((tmp_path / "my_lorry.toml").read_text()
                                            + "\n# edited\n")
    assert Study.from_dict(d, base_dir=tmp_path).fingerprint != fp   # the file is covered


@pytest.mark.parametrize("description", [
    "isotropic", pytest.param("surface", marks=pytest.mark.slow)])   # surface: ~20-60 s
def test_roads_are_drawn_for_each_tasks_own_wheel_paths(description):
    """Each task's road has its own vehicles' wheel paths (simulation.road_for), from the
    sample's random numbers: the H20-44 and the platoon (same paths) read the same road,
    and lane 1.83 reads the same lines at its own paths (the coherence depends on the
    distance only); other samples differ."""
    d = copy.deepcopy(GRID)
    d["grid"]["descriptions"] = [description]
    d["scenario"] = {"tyre_patch": "vehicle"}       # "surface": lines across each patch
    d["road"]["approach"] = 30.0
    st = Study.from_dict(d)
    br = study_bridge(st)
    # H20-44 / HS20-44 wheels at +-0.915 m; the union of every entry and lane
    np.testing.assert_allclose(road_paths(st), [-0.915, 0.915, 2.745])
    roads = {t.key: road_for(st, t, br) for t in st.tasks() if t.sample < 2}
    for s in (0, 1):
        ref = roads[f"{s}|20.0|{description}|vertical|h20_44|0.0"]
        rows = ref.meta.get("wheel_rows", [0, 1])
        for lane in (0.0, 1.83):
            for veh in ("h20_44", "platoon"):
                r = roads[f"{s}|20.0|{description}|vertical|{veh}|{lane}"]
                rw = r.meta.get("wheel_rows", [0, 1])
                np.testing.assert_allclose(r.y[rw], lane + np.array([-0.915, 0.915]))
                np.testing.assert_array_equal(r.z[rw], ref.z[rows])
                np.testing.assert_array_equal(r.x, ref.x)
    assert not np.array_equal(roads[f"0|20.0|{description}|vertical|h20_44|0.0"].z,
                              roads[f"1|20.0|{description}|vertical|h20_44|0.0"].z)
    if description == "surface":      # the 2D surface: more lines than paths, paths among them
        assert roads[f"0|20.0|{description}|vertical|h20_44|0.0"].y.size > 2
    # every vehicle entry x lane has the study's approach
    a = study_approach(st)
    for t in st.tasks()[:4]:
        sc = _scenario(st, t, roads[t.key])
        assert sc.approach == a


def test_old_study_keeps_its_task_keys_and_fingerprint_documents():
    d = copy.deepcopy(GRID)
    d["grid"] = {k: v for k, v in d["grid"].items() if k not in ("vehicles", "lane_offsets")}
    d.pop("vehicle_groups")
    d["vehicle"] = {"type": "h20_44"}
    st = Study.from_dict(d)
    assert [t.key for t in st.tasks()] == [f"{i}|20.0|isotropic|vertical" for i in range(3)]
    assert all(len(t.index) == 4 for t in st.tasks())
    assert set(st.physics_dict()) == {"study", "road", "bridge", "vehicles", "bumps",
                                      "scenario", "outputs", "backend_options", "task"}
    assert set(st.to_dict()["grid"]) == {"speeds", "descriptions", "backends"}
    assert "reference_vehicle" not in st.to_dict()["summary"]


def test_fingerprint_covers_the_vehicle_grid():
    fp = grid().fingerprint
    d = copy.deepcopy(GRID)
    d["grid"]["lane_offsets"] = [0.0, 1.5]
    assert Study.from_dict(d).fingerprint != fp
    d = copy.deepcopy(GRID)
    d["vehicle_groups"]["platoon"][0]["start"] = 14.0
    assert Study.from_dict(d).fingerprint != fp
    d = copy.deepcopy(GRID)
    d["summary"] = {"reference_vehicle": "platoon"}        # a summary setting only
    assert Study.from_dict(d).fingerprint == fp


@pytest.mark.parametrize("change, match", [
    ({"grid": {**GRID["grid"], "vehicles": ["nope"]}}, "unknown vehicle 'nope'"),
    ({"grid": {**GRID["grid"], "vehicles": []}}, r"\[grid\] vehicles must not be empty"),
    ({"grid": {**GRID["grid"], "lane_offsets": [0.0, "x"]}}, r"lane_offsets\[1\]"),
    ({"grid": {**GRID["grid"], "lane_offsets": [1.0, 1.0]}}, "listed twice"),
    ({"vehicle": {"type": "h20_44"}}, "exactly one of"),
    ({"vehicle_groups": {"platoon": [], "x": [{"type": "h20_44"}]}}, "platoon"),
    ({"vehicle_groups": {"platoon": [{"start": 1.0}]}}, "type is required"),
    ({"summary": {"reference_vehicle": "bus"}}, "reference_vehicle"),
    ({"summary": {"reference_lane": 9.0}}, "reference_lane"),
])
def test_bad_vehicle_grid_names_the_key(change, match):
    with pytest.raises(StudyError, match=match):
        grid(**change)


def test_lane_off_the_deck_is_refused_before_anything_runs(tmp_path):
    d = copy.deepcopy(GRID)
    d["grid"]["lane_offsets"] = [0.0, 4.0]          # wheel at 4.915 m on a 9 m deck
    with pytest.raises(StudyError, match="off the deck"):
        run_study(Study.from_dict(d), tmp_path / "o", workers=1, progress=False)
    assert not (tmp_path / "o" / "metrics.csv").exists()


def _paired(x, y, c=0.95):
    d = x - y
    half = stats.t.ppf(0.5 + c / 2, d.size - 1) * d.std(ddof=1) / np.sqrt(d.size)
    return d.mean(), d.mean() - half, d.mean() + half


def test_summarize_pairs_by_sample_across_vehicles_and_lanes():
    st = grid()
    rng = np.random.default_rng(11)
    rows = [{"key": t.key, "sample": t.sample, "speed": t.speed,
             "description": t.description, "backend": t.backend, "vehicle": t.vehicle,
             "lane": t.lane, "status": "ok",
             "metrics": {"daf_deflection": float(rng.normal(1.1, 0.05))}} for t in st.tasks()]
    header, body = summarize(st, rows)
    col = {h: i for i, h in enumerate(header)}

    def x(veh, lane):
        return np.array([r["metrics"]["daf_deflection"] for r in rows
                         if r["vehicle"] == veh and r["lane"] == lane])

    checked = 0
    for r in body:
        if r[col["metric"]] != "daf_deflection":
            continue
        veh, lane = r[col["vehicle"]], r[col["lane_offset"]]
        mean, lo, hi = _paired(x(veh, lane), x("h20_44", lane))
        assert r[col["vdiff_mean"]] == pytest.approx(mean, rel=1e-12, abs=1e-15)
        assert r[col["vdiff_low"]] == pytest.approx(lo, rel=1e-12, abs=1e-15)
        assert r[col["n_pairs_vehicle"]] == 3
        mean, lo, hi = _paired(x(veh, lane), x(veh, 0.0))
        assert r[col["ldiff_mean"]] == pytest.approx(mean, rel=1e-12, abs=1e-15)
        assert r[col["ldiff_high"]] == pytest.approx(hi, rel=1e-12, abs=1e-15)
        assert r[col["mean"]] == pytest.approx(x(veh, lane).mean(), rel=1e-14)
        checked += 1
    assert checked == 4
    h, b = metrics_table(st, rows)
    assert h[:6] == ["sample", "speed", "description", "backend", "vehicle", "lane_offset"]
    assert b[3][:6] == [0, 20.0, "isotropic", "vertical", "platoon", 1.83]


@pytest.mark.slow
def test_summary_paired_differences_across_vehicles_and_lanes(tmp_path):
    st = grid()
    run_study(st, tmp_path / "o", workers=1, progress=False, figures=False)
    m = read_metrics(tmp_path / "o")
    assert list(m["vehicle"][:4]) == ["h20_44", "h20_44", "platoon", "platoon"]
    np.testing.assert_array_equal(m["lane_offset"][:4], [0.0, 1.83, 0.0, 1.83])
    header, rows = read_csv(tmp_path / "o" / "summary.csv")
    col = {h: i for i, h in enumerate(header)}
    metric = "daf_deflection"

    def x(veh, lane):
        sel = (m["vehicle"] == veh) & (m["lane_offset"] == lane)
        return m[metric][sel]

    for r in rows:
        if r[col["metric"]] != metric:
            continue
        veh, lane = r[col["vehicle"]], float(r[col["lane_offset"]])
        if veh != "h20_44":
            mean, lo, hi = _paired(x(veh, lane), x("h20_44", lane))
            assert float(r[col["vdiff_mean"]]) == pytest.approx(mean, rel=1e-12, abs=1e-15)
            assert float(r[col["vdiff_low"]]) == pytest.approx(lo, rel=1e-10)
            assert float(r[col["vdiff_high"]]) == pytest.approx(hi, rel=1e-10)
            assert abs(mean) > 1e-4                    # the two vehicles do differ
        if lane != 0.0:
            mean, lo, hi = _paired(x(veh, lane), x(veh, 0.0))
            assert float(r[col["ldiff_mean"]]) == pytest.approx(mean, rel=1e-12, abs=1e-15)
            assert float(r[col["ldiff_high"]]) == pytest.approx(hi, rel=1e-10)
    report = (tmp_path / "o" / "report.md").read_text()
    assert "| vehicle | lane (m) |" in report and "union of all their wheel paths" in report
    assert "x 2 vehicles x 2 lane offsets = 12 tasks" in report


def test_grid_text_names_every_dimension_in_dry_run_and_report():
    st = grid()
    assert st.grid_text() == ("3 samples x 1 speeds x 1 road descriptions x 1 backends x "
                              "2 vehicles x 2 lane offsets = 12 tasks")
    plain = copy.deepcopy(GRID)
    del plain["grid"]["vehicles"], plain["grid"]["lane_offsets"], plain["vehicle_groups"]
    plain["vehicle"] = {"type": "h20_44"}
    assert Study.from_dict(plain).grid_text().endswith("1 backends = 3 tasks")


def test_pre_run_memory_check_counts_the_paths_of_every_vehicle_and_lane(monkeypatch):
    # the road of a sample covers the union of the wheel paths (3 here: 2 lanes x 2
    # tracks, 1.83 - 0.915 = 0.915 shared), so the estimate is for 3 tracks, not 2
    import vbi_backends.resources as res
    from vbi_backends.study.tasks import _validate_simulation

    seen = []
    monkeypatch.setattr(res, "check_road", lambda length, dx, n: seen.append(n))
    st = grid()
    _validate_simulation(st)
    assert seen == [road_paths(st).size] and road_paths(st).size == 3
