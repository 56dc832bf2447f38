"""Speed profiles (braking) and travel direction in study and scenario files."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from vbi_backends import builders
from vbi_backends.scenario_io import scenario_from_dict
from vbi_backends.study import Study, StudyError, simulate_task
from vbi_backends.study.plan import study_approach, study_bridge
from vbi_backends.study.simulation import _scenario, road_for

BASE = {
    "study": {"name": "motion", "seed": 3, "samples": 1},
    "grid": {"speeds": [15.0, 20.0], "descriptions": ["isotropic"], "backends": ["planar"]},
    "road": {"class": "A", "dx": 0.1},
    "bridge": {"type": "beam", "spans": [20.0], "EI": 3.0e10, "mass_per_length": 15000.0,
               "n_elements": 10, "damping": 0.02},
    "vehicle": {"type": "h20_44"},
}


def study(**vehicle) -> Study:
    d = copy.deepcopy(BASE)
    d["vehicle"].update(vehicle)
    return Study.from_dict(d)


def test_constant_acceleration_profile_is_v0_plus_a_t():
    p = builders.build_speed_profile({"type": "constant_acceleration", "a": -2.0,
                                      "t_start": 0.5}, "sp", 20.0)
    t = np.array([0.0, 0.5, 3.0, 10.5, 12.0])
    # by hand: 20 until 0.5 s, then 20 - 2 (t - 0.5) down to 0 at 10.5 s, then at rest
    np.testing.assert_allclose(p.speed(t), [20.0, 20.0, 15.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(p.acceleration([1.0, 11.0]), [-2.0, 0.0])
    assert p.distance(10.5) == pytest.approx(20 * 0.5 + 20.0 ** 2 / (2 * 2.0), rel=1e-12)
    up = builders.build_speed_profile({"type": "constant_acceleration", "a": 1.5, "v1": 26.0},
                                      "sp", 20.0)
    assert up.t == (0.0, 4.0) and up.v == (20.0, 26.0)


@pytest.mark.parametrize("table, match", [
    ({"type": "constant_acceleration", "a": -2.0, "v1": -1.0}, "negative speed"),
    ({"type": "constant_acceleration", "a": 2.0}, "v1"),
    ({"type": "constant_acceleration", "a": 0.0}, " a "),
    ({"type": "constant_acceleration", "a": 2.0, "v1": 5.0}, "cannot take the speed"),
    ({"type": "constant_acceleration", "a": "x"}, " a must be a finite number"),
    ({"type": "constant_acceleration", "a": -1.0, "dist": 3}, "dist"),
    ({"type": "cubic"}, "type must be"),
    ({"v0": 20.0, "v1": -2.0, "duration": 3.0}, "negative speed"),
])
def test_bad_speed_profile_names_the_key(table, match):
    with pytest.raises(ValueError, match=match) as e:
        builders.build_speed_profile(table, "[vehicle] speed_profile", 20.0)
    assert "speed_profile" in str(e.value)


def test_scenario_file_braking_and_direction():
    data = {"bridge": {"type": "beam", "spans": [20.0]},
            "passes": [{"type": "h20_44", "speed": 20.0, "cg_height": 1.2,
                        "speed_profile": {"type": "constant_acceleration", "a": -3.0,
                                          "v1": 5.0}},
                       {"type": "h20_44", "speed": 15.0, "direction": -1, "start": 60.0,
                        "lane_offset": 1.8}],
            "settings": {"approach": 20.0}}
    sc, _, _ = scenario_from_dict(data)
    p0, p1 = sc.passes
    assert p0.profile.v == (20.0, 5.0) and p0.profile.t == (0.0, 5.0)
    assert p1.direction == -1 and p1.profile is None
    data["passes"][1]["direction"] = 0
    with pytest.raises(ValueError, match=r"passes\[1\].*direction"):
        scenario_from_dict(data)


def test_study_braking_profile_starts_at_every_grid_speed():
    st = study(cg_height=1.2, speed_profile={"type": "constant_acceleration", "a": -2.0,
                                             "v1": 5.0, "t_start": 1.0})
    for j, v in enumerate(st.speeds):
        task = st.tasks()[j]
        assert task.speed == v
        (p,) = _scenario(st, task, None).passes
        assert p.profile.v == (v, v, 5.0)
        assert p.profile.t == pytest.approx((0.0, 1.0, 1.0 + (v - 5.0) / 2.0), rel=1e-12)
    m = simulate_task(st, st.tasks()[0])       # runs end to end on the study's road
    assert 1.0 < m["daf_deflection"] < 2.0


@pytest.mark.parametrize("vehicle, match", [
    ({"speed_profile": {"t": [0.0, 2.0], "v": [15.0, 10.0]}}, "grid speed 20"),
    ({"speed_profile": {"type": "constant_acceleration", "a": -2.0, "v1": -3.0}},
     "negative speed"),
    ({"direction": 2}, "direction"),
    ({"speed_profile": {"type": "constant_acceleration", "a": -2.0}}, "cg_height"),
])
def test_bad_study_motion_keys(vehicle, match):
    with pytest.raises(StudyError, match=match):
        st = study(**vehicle)
        _scenario(st, st.tasks()[0], None)


def test_opposing_vehicle_in_a_study_starts_beyond_the_deck_on_the_road():
    d = copy.deepcopy(BASE)
    d.pop("vehicle")
    d["vehicles"] = [{"type": "h20_44", "lane_offset": -1.8},
                     {"type": "h20_44", "lane_offset": 1.8, "direction": -1, "start": 2.0}]
    st = Study.from_dict(d)
    br = study_bridge(st)
    veh_len = 4.27                                      # H20-44 axle spacing, m
    for task in st.tasks():
        road = road_for(st, task, br)
        sc = _scenario(st, task, road)                  # the Scenario checks road coverage
        p = sc.passes[1]
        ts = p.vehicle.settling_time(0.01)
        deck_end = study_approach(st) + br.length
        assert p.direction == -1
        assert p.start == pytest.approx(deck_end + veh_len + 2.0 + task.speed * ts, rel=1e-9)
        assert road.x[-1] >= sc.road_extent()[1]
