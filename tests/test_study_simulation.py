"""The real task: bridge, vehicle, paired wheel tracks, Scenario, metrics.

The task is checked against the documented recipe written out by hand (the
public roadsurf / vbi_backends calls), and the pairing of roads across
descriptions, speeds and backends is checked on the generated tracks.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

import roadsurf as rs
import vbi_backends as vbi
from vbi_backends.builders import wheel_paths
from vbi_backends.study import Study, StudyError, run_study, simulate_task
from vbi_backends.study.plan import ROAD_LEAD, ROAD_RUN_OUT
from vbi_backends.study.simulation import check_models, road_for

REAL = {
    "study": {"name": "real", "seed": 99, "samples": 2},
    "grid": {"speeds": [15.0, 25.0], "descriptions": ["identical", "independent", "isotropic"],
             "backends": ["planar", "vertical"]},
    "road": {"class": "C", "dx": 0.1, "approach": 10.0},
    "bridge": {"type": "beam", "spans": [20.0], "EI": 3.0e10, "mass_per_length": 15000.0,
               "n_elements": 10, "damping": 0.02},
    "vehicle": {"type": "h20_44", "lane_offset": 0.25},
}


def real(**changes) -> Study:
    d = copy.deepcopy(REAL)
    for k, v in changes.items():
        d[k] = v
    return Study.from_dict(d)


def test_wheel_paths_of_the_h20_44():
    v = vbi.vehicles.h20_44()
    np.testing.assert_allclose(wheel_paths(v, 0.25), [0.25 - 0.915, 0.25 + 0.915])
    np.testing.assert_allclose(wheel_paths(v.planar(), 0.0), [-0.915, 0.915])


def test_roads_are_paired_across_descriptions_speeds_and_backends():
    st = real()
    br = vbi.bridges.beam(spans=[20.0], EI=3.0e10, mass_per_length=15000.0, n_elements=10)
    tasks = st.tasks()
    roads = {t.key: road_for(st, t, br) for t in tasks}
    for t in tasks:
        z = roads[t.key].z
        same_sample = [u for u in tasks if u.sample == t.sample]
        for u in same_sample:
            # track 0 is the same profile for every description (roadsurf pairing contract)
            np.testing.assert_array_equal(roads[u.key].z[0], z[0])
            if u.description == t.description:            # other speed / backend: same road
                np.testing.assert_array_equal(roads[u.key].z, z)
    a = roads["0|15.0|isotropic|planar"].z
    b = roads["1|15.0|isotropic|planar"].z
    assert not np.array_equal(a, b)
    ident = roads["0|15.0|identical|planar"].z
    np.testing.assert_array_equal(ident[0], ident[1])


def test_road_cache_returns_the_generated_road_read_only(monkeypatch):
    import roadsurf as rs
    import vbi_backends.study.simulation as simulation

    st = real()
    br = vbi.bridges.beam(spans=[20.0], EI=3.0e10, mass_per_length=15000.0, n_elements=10)
    task = st.tasks()[5]
    monkeypatch.setattr(simulation, "_ROADS", {})
    calls = []
    tracks = rs.tracks

    def counting(*args, **kwargs):
        calls.append(1)
        return tracks(*args, **kwargs)

    monkeypatch.setattr(rs, "tracks", counting)
    first = road_for(st, task, br)
    twins = [u for u in st.tasks() if u.sample == task.sample
             and u.description == task.description]   # other speeds and backends
    assert len(twins) == 4 and all(road_for(st, u, br) is first for u in twins)
    assert len(calls) == 1                                 # generated once
    assert not first.z.flags.writeable
    other = real(road={"class": "B", "dx": 0.1, "approach": 10.0})   # another [road]
    assert not np.array_equal(road_for(other, task, br).z, first.z)
    monkeypatch.setattr(simulation, "_ROADS", {})          # a fresh generation: the same road
    np.testing.assert_array_equal(road_for(st, task, br).z, first.z)


def test_simulate_task_equals_the_documented_recipe():
    st = real()
    task = st.tasks()[5]          # sample 0, 25 m/s, isotropic... (grid order)
    got = simulate_task(st, task)
    # The recipe of docs/studies.md, written out with the public API:
    br = vbi.bridges.beam(spans=[20.0], EI=3.0e10, mass_per_length=15000.0, n_elements=10,
                          damping=0.02)
    veh = vbi.vehicles.h20_44()
    ss = np.random.SeedSequence(99, spawn_key=(task.sample,))
    # the road frame: from x = -1 m (ROAD_LEAD) to 400 m (ROAD_RUN_OUT) past the deck end
    tr = rs.tracks(rs.ISO8608("C"), [0.25 - 0.915, 0.25 + 0.915],
                   length=1.0 + 10.0 + 20.0 + 400.0, dx=0.1,
                   coherence=task.description, seed=ss)
    tr = rs.Tracks(x=tr.x - 1.0, y=tr.y, z=tr.z, psd=tr.psd, coherence=tr.coherence,
                   seed=tr.seed, meta=tr.meta)
    sc = vbi.Scenario(bridge=br, vehicle=veh, speed=task.speed, lane_offset=0.25, road=tr,
                      approach=10.0)
    res = vbi.simulate(sc, backend=task.backend)
    expected = {
        "daf_deflection": res.daf("deflection"),
        "daf_moment": res.daf("moment"),
        # per tyre, each over its samples on the deck
        "max_contact_force": float(res.tyre_forces()[res.tyre_on_deck()].max()),
        "dlc": float(np.nanmax(res.dlc())),
        "liftoff_count": float(res.tyre_liftoff(window="deck").total),
        "body_acc_rms": res.body_acceleration_rms(),
        "body_acc_rms_wk": res.body_acceleration_rms(weighted=True),
    }
    assert got == expected                      # bit for bit
    assert 1.0 < got["daf_deflection"] < 2.0    # a rough road amplifies the static response


def test_extra_output_point_and_time_histories(tmp_path):
    d = copy.deepcopy(REAL)
    d["study"]["samples"] = 1
    d["grid"] = {"speeds": [20.0], "descriptions": ["isotropic"], "backends": ["vertical"]}
    d["outputs"] = {"quantities": ["daf_deflection"], "points": ["midspan", 5.0],
                    "time_histories": True}
    st = Study.from_dict(d)
    metrics, hist = simulate_task(st, st.tasks()[0])
    assert set(metrics) == {"daf_deflection", "daf_deflection@5m"}
    assert metrics["daf_deflection@5m"] != metrics["daf_deflection"]
    assert hist["contact_force"].shape[0] == hist["t"].size   # (nt, wheels of the model)
    r = run_study(st, tmp_path, workers=1, progress=False, figures=False)
    assert r.n_ok == 1 and list(tmp_path.glob("histories/*.npz"))


@pytest.mark.parametrize(("changes", "match"), [
    ({"backend_options": {"planar": {"warp": 9}}}, r"backend_options.planar.*warp"),
    ({"bridge": {"type": "tower"}}, r"\[bridge\] type must be one of"),
    ({"bridge": {"type": "beam", "spanz": [20.0]}}, r"\[bridge\] \(beam\)"),
    ({"vehicle": {"type": "bicycle"}}, r"\[vehicle\] type must be one of"),
    ({"road": {"class": "C", "approach": 1.0}}, "approach must be >= start"),
    ({"road": {"class": "C", "dx": 0.5}}, "dx must be <= 1/"),
    ({"scenario": {"dt": 1.0}}, "dt=1 s is too coarse"),
    ({"bumps": [{"x": 5.0, "height": 0.02}]}, r"bumps\[0\]"),
])
def test_models_are_checked_before_anything_runs(tmp_path, changes, match):
    st = real(**changes)
    with pytest.raises(StudyError, match=match):
        check_models(st)
    with pytest.raises(StudyError, match=match):
        run_study(st, tmp_path / "out", workers=1)
    assert not (tmp_path / "out").exists()


def test_real_study_table_is_identical_for_1_and_2_workers(tmp_path):
    d = copy.deepcopy(REAL)
    d["study"]["samples"] = 1
    d["grid"]["descriptions"] = ["identical", "surface"]
    st = Study.from_dict(d)
    r1 = run_study(st, tmp_path / "w1", workers=1, progress=False, figures=False)
    r2 = run_study(st, tmp_path / "w2", workers=2, progress=False, figures=False)
    assert r1.n_ok == r2.n_ok == st.n_tasks == 8
    for name in ("metrics.csv", "summary.csv"):
        assert (tmp_path / "w1" / name).read_bytes() == (tmp_path / "w2" / name).read_bytes()


def test_two_trucks_side_by_side_and_following():
    """[[vehicles]]: a truck in each lane plus a follower; the road has one track per
    wheel path, and the extra load raises the static response (so the metrics change)."""
    d = copy.deepcopy(REAL)
    del d["vehicle"]
    d["road"]["approach"] = 20.0
    d["vehicles"] = [{"type": "h20_44", "lane_offset": 1.75, "start": 10.0},
                     {"type": "h20_44", "lane_offset": -1.75, "start": 0.0}]
    st = Study.from_dict(d)
    br = vbi.bridges.beam(spans=[20.0], EI=3.0e10, mass_per_length=15000.0, n_elements=10)
    road = road_for(st, st.tasks()[0], br)
    np.testing.assert_allclose(road.y, [-2.665, -0.835, 0.835, 2.665])
    # the road frame: approach + deck + ROAD_RUN_OUT, on the dx = 0.1 grid from -ROAD_LEAD
    assert road.x[0] == -ROAD_LEAD
    assert abs(road.x[-1] - (20.0 + 20.0 + ROAD_RUN_OUT)) <= 0.05 + 1e-12
    two = simulate_task(st, st.tasks()[0])
    one = simulate_task(real(), real().tasks()[0])
    assert set(two) == set(one)
    assert two["max_contact_force"] > 0 and np.isfinite(two["daf_deflection"])
    assert two != one
    with pytest.raises(StudyError, match="exactly one of a \\[vehicle\\] table"):
        Study.from_dict({**d, "vehicle": {"type": "h20_44"}})
    bad = copy.deepcopy(d)
    bad["vehicles"][0]["start"] = -1.0
    with pytest.raises(StudyError, match=r"vehicles\[0\] start must be >= 0"):
        Study.from_dict(bad)


def test_large_deck_eigen_is_bit_reproducible_within_a_process():
    """Studies need bit-identical results whatever the task order in a worker: the
    shift-invert Lanczos of a large deck (n_dof > 400) must not depend on earlier
    ARPACK calls (ARPACK's own random start vector does)."""
    br = vbi.bridges.slab(length=20.0, width=8.0, thickness=0.8, mesh=(24, 8))
    assert br.n_dof > 400
    f1, s1 = br.eigen(5)
    f2, s2 = br.eigen(5)
    np.testing.assert_array_equal(f1, f2)
    np.testing.assert_array_equal(s1, s2)


def test_slab_deck_study_identical_for_1_and_2_workers(tmp_path):
    d = copy.deepcopy(REAL)
    d["study"]["samples"] = 1
    d["bridge"] = {"type": "slab", "length": 20.0, "width": 8.0, "thickness": 0.8,
                   "mesh": [24, 8], "damping": 0.02}
    d["grid"] = {"speeds": [15.0, 25.0], "descriptions": ["isotropic", "surface"],
                 "backends": ["modal"]}
    d["backend_options"] = {"modal": {"n_modes": 8}}
    st = Study.from_dict(d)
    r1 = run_study(st, tmp_path / "w1", workers=1, progress=False, figures=False)
    r2 = run_study(st, tmp_path / "w2", workers=2, progress=False, figures=False)
    assert r1.n_ok == r2.n_ok == 4
    assert (tmp_path / "w1" / "metrics.csv").read_bytes() == \
        (tmp_path / "w2" / "metrics.csv").read_bytes()


def test_pool_survives_numba_threads_started_in_the_parent(tmp_path):
    # numba's parallel thread pool does not survive fork(): once the parent has run a
    # parallel kernel (here a randomization surface), forked workers that generate
    # "surface" roads used to crash; the runner then starts its pool by forkserver.
    from vbi_backends.study.pool import _numba_threads_started, _start_method

    rs.surface_at(rs.ISO8608("C"), np.linspace(0.0, 5.0, 20), np.array([-0.9, 0.9]), seed=3)
    assert _numba_threads_started()
    assert _start_method(None) in (None, "forkserver")  # never "fork" now
    assert _start_method("spawn") == "spawn"  # an explicit choice is kept
    d = copy.deepcopy(REAL)
    d["study"]["samples"] = 1
    d["grid"] = {"speeds": [20.0], "descriptions": ["surface"], "backends": ["planar"]}
    st = Study.from_dict(d)
    r = run_study(st, tmp_path / "w2", workers=2, progress=False, figures=False)
    assert r.n_ok == st.n_tasks == 1


def test_contact_metrics_are_per_tyre_on_every_backend():
    """Issue 13, 6: max_contact_force and liftoff_count compare like with like. On a
    symmetric case (the H20-44 centred on a beam, one profile under every wheel, a bump
    across the lane that lifts the wheels) the 3D truck is exactly its pitch-plane model,
    so coupled-fem (rigid contact), modal and planar must agree per tyre; before, planar
    reported the AXLE force (twice the tyre force). Modal: 20 of the 30 beam modes, the
    rest quasi-static-free (truncation ~1e-3 in forces)."""
    d = copy.deepcopy(REAL)
    d["grid"] = {"speeds": [20.0], "descriptions": ["identical"],
                 "backends": ["coupled-fem", "modal", "planar"]}
    d["vehicle"] = {"type": "h20_44", "lane_offset": 0.0}
    d["bumps"] = [{"x": 20.0, "height": 0.08, "length": 0.6}]
    d["backend_options"] = {"coupled-fem": {"penalty": None}, "modal": {"penalty": None}}
    st = Study.from_dict(d)
    got = {t.backend: simulate_task(st, t) for t in st.tasks()}
    ref = got["coupled-fem"]
    assert ref["liftoff_count"] >= 2           # the bump lifts the wheels
    assert got["planar"]["max_contact_force"] == pytest.approx(ref["max_contact_force"],
                                                               rel=1e-6)
    assert got["planar"]["liftoff_count"] == ref["liftoff_count"]
    assert got["modal"]["max_contact_force"] == pytest.approx(ref["max_contact_force"],
                                                              rel=5e-3)
    assert got["modal"]["liftoff_count"] == ref["liftoff_count"]


def test_tyre_forces_split_a_lumped_wheel_by_stiffness_share():
    veh = vbi.vehicles.h20_44(dual_tyres=True)
    br = vbi.bridges.beam(spans=[10.0], EI=1e10, mass_per_length=1e4, n_elements=10)
    res = vbi.simulate(vbi.Scenario(bridge=br, vehicle=veh, speed=15.0), "vertical")
    f = res.tyre_forces()
    assert f.shape[1] == 6                     # 2 front tyres + 4 dual rear tyres
    # static: every tyre carries its static load (shares kt_i / sum kt of its lumped wheel)
    np.testing.assert_allclose(f[0], veh.static_wheel_loads(), rtol=1e-9)
    np.testing.assert_allclose(f.sum(axis=1), res.contact_force.sum(axis=1), rtol=1e-12)
    assert res.tyre_liftoff().count.shape == (6,)


def test_default_study_approach_is_the_run_in_rule():
    """Without [road] approach the deck starts at APPROACH_BOUND in every road (one road
    per sample for every speed), and each speed starts its vehicles so that they get
    their own run-in v * t_settle (the Scenario's run-in rule) before the deck."""
    from vbi_backends.study.plan import APPROACH_BOUND, start_shift, study_approach
    from vbi_backends.study.simulation import _scenario

    d = copy.deepcopy(REAL)
    del d["road"]["approach"]
    st = Study.from_dict(d)
    veh = vbi.vehicles.h20_44()
    ts = veh.settling_time(0.01)
    assert study_approach(st) == APPROACH_BOUND       # the road frame's deck start
    br = vbi.bridges.beam(spans=[20.0], EI=3.0e10, mass_per_length=15000.0, n_elements=10,
                          damping=0.02)
    by_speed = {}
    for t in [u for u in st.tasks() if u.sample == 0 and u.description == "isotropic"]:
        road = road_for(st, t, br)
        sc = _scenario(st, t, road)
        front_at_deck = (sc.approach - sc.passes[0].start - veh.length) / t.speed
        assert front_at_deck == pytest.approx(ts)            # the run-in of the rule
        assert sc.passes[0].start == pytest.approx(start_shift(st, t.speed))
        by_speed.setdefault(t.speed, road)
    a, b = by_speed[15.0], by_speed[25.0]
    np.testing.assert_array_equal(a.z, b.z)                  # same road at every speed
    check_models(st)
    assert np.isfinite(simulate_task(st, st.tasks()[0])["dlc"])


def test_surface_description_with_a_tyre_patch_is_the_paired_strip():
    # with a tyre patch of finite width the "surface" road is the 2D strip under the
    # patches; its wheel-path rows are the "isotropic" tracks bit for bit (paired), so a
    # surface - isotropic difference can only come from what the patch's width sees
    d = copy.deepcopy(REAL)
    d["grid"]["descriptions"] = ["isotropic", "surface"]
    d["scenario"] = {"tyre_patch": "vehicle"}
    st = Study.from_dict(d)
    br = vbi.bridges.beam(spans=[20.0], EI=3.0e10, mass_per_length=15000.0, n_elements=10)
    iso = next(t for t in st.tasks() if t.description == "isotropic" and t.sample == 0)
    sur = next(t for t in st.tasks() if t.description == "surface" and t.sample == 0
               and t.speed == iso.speed and t.backend == iso.backend)
    a, b = road_for(st, iso, br), road_for(st, sur, br)
    rows = b.meta["wheel_rows"]
    np.testing.assert_array_equal(b.y[rows], a.y)
    np.testing.assert_array_equal(b.z[rows], a.z)
    np.testing.assert_array_equal(b.x, a.x)
    # lines across the widest (rear, 0.508 m) patch at 0.05 m around each wheel path
    assert len(b.y) > len(a.y) and np.all(np.diff(b.y) > 0)
    half = 0.5 * max(float(np.max(vbi.vehicles.h20_44().patch_width)), 0.0)
    assert b.y[0] == pytest.approx(a.y[0] - 0.05 * round(half / 0.05))
    # the road is readable by a Scenario of the study (every backend reads this road)
    res = simulate_task(st, sur)
    assert np.isfinite(res["max_contact_force"])
