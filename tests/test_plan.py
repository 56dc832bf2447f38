"""The planning layer (vbi_backends.plan) and the study cell's plan (study/plan.py).

The road need is checked against hand computations of constant-speed crossings (exact
up to the round-off of a few additions, rtol 1e-12); the fitted approach against its
closed form (the bisection's bracket / 2**60 and the 1e-9 m fit tolerance); the cell
plan's reuse by counting its builds.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

import vbi_backends as vbi
from vbi_backends import plan
from vbi_backends.study import Study, simulation
from vbi_backends.study import plan as study_plan
from vbi_backends.study.runner import cell_key

RTOL = 1e-12          # a few additions of O(100) m numbers: n * eps


def _beam() -> vbi.bridges.Bridge:
    return vbi.bridges.beam(spans=[20.0], EI=3.0e10, mass_per_length=15000.0, n_elements=10)


def _two_vehicle_scenario(**kw) -> vbi.Scenario:
    lead, follow = vbi.vehicles.h20_44(), vbi.vehicles.half_car()
    passes = [vbi.VehiclePass(lead, 20.0, 0.5, 0.0),
              vbi.VehiclePass(follow, 20.0, -1.0, -10.0)]
    return vbi.Scenario(bridge=_beam(), passes=passes, approach=30.0,
                        tyre_patch=(0.3, 0.2), **kw)


def test_road_need_of_two_vehicles_equals_the_hand_computation():
    sc = _two_vehicle_scenario()
    need = plan.road_need(sc)
    # the follower's rearmost wheel (start -10 m) leaves the deck end (30 + 20 m) last:
    # t = 60 m / 20 m/s = 3 s; the lead's front axle is then at 0 + 4.27 + 60 m
    assert need.x0 == pytest.approx(-10.0 - 0.15, rel=RTOL)
    assert need.x1 == pytest.approx(4.27 + 60.0 + 0.15, rel=RTOL)
    assert need.half_length == 0.15 and need.half_width == 0.1
    np.testing.assert_allclose(need.paths, [-1.0, 0.5 - 0.915, 0.5 + 0.915], rtol=RTOL)
    # road_length: deck end + max(start + length) - min(start) + margin = 50 + 4.27 + 10 + 2,
    # below x1 + margin (the patch): the generated road ends at x1 + ROAD_MARGIN
    assert plan.generated_road_end(sc, need) == pytest.approx(4.27 + 60.15 + 2.0, rel=RTOL)
    cp = plan.plan_crossing(sc, time_step=True)
    assert cp.duration == pytest.approx(3.0, rel=RTOL)
    assert (cp.deck_start, cp.deck_end) == (30.0, 50.0)
    assert cp.road == need and cp.dt == sc.time_step()[0]
    assert [p[0].shape for p in cp.patches] == [(4,), (2,)]


def test_road_need_and_the_scenario_agree():
    sc = _two_vehicle_scenario(extra_time=0.5)
    need = plan.road_need(sc)
    np.testing.assert_allclose((need.x0, need.x1), sc.road_extent(), rtol=RTOL)
    assert plan.crossing_duration(sc.passes, sc.deck_start, sc.deck_end, 0.5) == \
        pytest.approx(sc.duration, rel=RTOL)
    # extra_time: the lead runs 0.5 s * 20 m/s further
    assert need.x1 == pytest.approx(4.27 + 60.0 + 10.0 + 0.15, rel=RTOL)


def test_road_length_of_a_platoon_and_of_two_speeds():
    # one speed: deck_end + max(start + length) - min(start) + margin
    assert plan.road_length(50.0, [(4.0, 0.0, 10.0), (3.0, -8.0, 10.0)]) == \
        pytest.approx(50.0 + 4.0 + 8.0 + plan.ROAD_MARGIN, rel=RTOL)
    # two speeds: the slower one leaves last, t = (50 + 8) / 5 s; the fast front at 4 + 10 t
    got = plan.road_length(50.0, [(4.0, 0.0, 10.0), (3.0, -8.0, 5.0)])
    assert got == pytest.approx(4.0 + 10.0 * 58.0 / 5.0 + plan.ROAD_MARGIN, rel=RTOL)


def test_fitted_approach_equals_the_closed_form_for_a_short_road():
    veh = vbi.vehicles.h20_44()
    passes = [vbi.VehiclePass(veh, 20.0, 0.0, 0.0)]
    # one constant-speed pass: its front ends at approach + bridge + length (+ half patch)
    a, fitted = plan.fitted_approach(passes, 20.0, road_end=60.0, rule=80.0,
                                     shortest=veh.length, half_length=0.1)
    assert fitted
    # the bisection's error is (rule - shortest) / 2**60 ~ 7e-17 m, plus the 1e-9 m slack
    assert a == pytest.approx(60.0 - 20.0 - veh.length - 0.1, abs=2e-9)
    assert plan.fitted_approach(passes, 20.0, 200.0, 80.0, veh.length) == (80.0, False)


def test_batch_key_is_the_runner_cell_key():
    st = Study.from_dict(copy.deepcopy(STUDY))
    tasks = st.tasks()
    keys = {cell_key(st, t) for t in tasks}
    assert len(keys) == len(st.speeds) * len(st.backends)
    for t in tasks:
        assert cell_key(st, t) == plan.batch_key(t.index[1], t.index[3], (), None)


STUDY = {
    "study": {"name": "plan", "seed": 7, "samples": 3},
    "grid": {"speeds": [15.0, 25.0], "descriptions": ["identical", "isotropic"],
             "backends": ["planar"]},
    "road": {"class": "C", "dx": 0.1, "approach": 10.0},
    "bridge": {"type": "beam", "spans": [20.0], "EI": 3.0e10, "mass_per_length": 15000.0,
               "n_elements": 10, "damping": 0.02},
    "vehicle": {"type": "h20_44", "lane_offset": 0.25},
}


def test_the_cell_plan_is_built_once_per_cell(monkeypatch):
    st = Study.from_dict(copy.deepcopy(STUDY))
    monkeypatch.setattr(study_plan, "_PLANS", {})
    counts = {"cell": 0, "road": 0}
    cell_build, road_build = study_plan._build_cell_plan, study_plan._build_road_plan

    def count_cell(*args):
        counts["cell"] += 1
        return cell_build(*args)

    def count_road(*args):
        counts["road"] += 1
        return road_build(*args)

    monkeypatch.setattr(study_plan, "_build_cell_plan", count_cell)
    monkeypatch.setattr(study_plan, "_build_road_plan", count_road)
    first = cell_key(st, st.tasks()[0])
    cell = [t for t in st.tasks() if cell_key(st, t) == first]   # 3 samples x 2 descriptions
    assert len(cell) == 6
    out = simulation.run_simulations(st, cell)
    assert counts == {"cell": 1, "road": 1}
    # a second cell (the other speed) has its own crossing but reads the same road
    other = [t for t in st.tasks() if cell_key(st, t) != first][:1]
    simulation.run_simulations(st, other)
    assert counts == {"cell": 2, "road": 1}
    # reproducible: the same tasks from a fresh process cache give the same metrics
    monkeypatch.setattr(study_plan, "_PLANS", {})
    monkeypatch.setattr(simulation, "_ROADS", {})
    assert simulation.run_simulations(st, cell) == out
    for t, got in zip(cell, out):
        assert got == simulation.run_simulation(st, t)


def test_the_cell_scenario_is_the_study_scenario():
    st = Study.from_dict(copy.deepcopy(STUDY))
    task = st.tasks()[3]
    cp = study_plan.cell_plan(st, task)
    sc = simulation.scenario_for(st, task, None)
    assert sc.approach == cp.approach == 10.0
    assert sc.passes[0].speed == task.speed and sc.passes[0].lane_offset == 0.25
    assert cp.bridge is study_plan.study_bridge(st)


def test_a_defaulted_approach_on_a_short_road_is_the_closed_form():
    veh = vbi.vehicles.h20_44()
    x = np.arange(0.0, 60.0 + 1e-9, 0.1)
    road = rs_profile(x)
    with pytest.warns(UserWarning, match="too short for the default run-in approach"):
        sc = vbi.Scenario(bridge=_beam(), vehicle=veh, speed=20.0, road=road)
    # the front axle must end by the road end less one 50 ms step at 20 m/s (1 m):
    # approach + 20 m deck + 4.27 m = 59 m, up to the 1e-9 m fit slack and the bisection
    assert sc.approach == pytest.approx(60.0 - 1.0 - 20.0 - veh.length, abs=2e-9)
    assert sc.road_extent()[1] <= 59.0 + 2e-9


def rs_profile(x: np.ndarray):
    import roadsurf as rs

    return rs.Profile(x=x, z=np.zeros_like(x))


def test_a_generated_scenario_road_covers_the_road_need():
    from vbi_backends.scenario_io import scenario_from_dict

    data = {"bridge": {"type": "beam", "spans": [20.0], "EI": 3.0e10,
                       "mass_per_length": 15000.0, "n_elements": 10},
            "passes": [{"type": "h20_44", "speed": 18.0, "start": 0.2},
                       {"type": "half_car", "speed": 18.0, "lane_offset": 1.5, "start": 0.2}],
            "road": {"class": "C", "seed": 4, "dx": 0.05},
            "settings": {"approach": 12.0, "tyre_patch": [0.25, 0.3]}}
    sc, _, _ = scenario_from_dict(data)
    need = plan.road_need(sc)
    np.testing.assert_allclose(sc.road.y, need.paths, rtol=RTOL)
    # one track per wheel path: the h20's two (lane 0) and the half car's one (lane 1.5)
    np.testing.assert_allclose(need.paths, [-0.915, 0.915, 1.5], rtol=RTOL)
    # the road runs from 0 to the need's end + margin (within one profile step)
    assert sc.road.x[0] == 0.0
    assert abs(sc.road.x[-1] - (need.x1 + plan.ROAD_MARGIN)) <= 0.05
