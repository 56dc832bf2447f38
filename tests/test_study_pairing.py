"""A sample's road under a vehicle does not change when an unrelated input changes.

Every generated road of a study lies in one frame fixed by the bridge and ``[road]``
(``study.plan.road_frame``) and is drawn for the wheel paths of the task's own vehicles,
so editing another grid vehicle (its body mass: another run-in), the speed list (another
top-speed approach) or adding a lane leaves it bit-identical (same inputs, same seed:
the reproducibility contract), and so does the task's result.
"""

from __future__ import annotations

import copy
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from vbi_backends.study import Study, StudyError, simulate_task
from vbi_backends.study.plan import (
    APPROACH_BOUND,
    ROAD_LEAD,
    ROAD_RUN_OUT,
    road_frame,
    study_approach,
    study_bridge,
)
from vbi_backends.study.simulation import check_models, road_for
from vbi_backends.vehicles import library

BASE = {
    "study": {"name": "pairing", "seed": 11, "samples": 2},
    "grid": {"speeds": [20.0], "descriptions": ["isotropic"], "backends": ["vertical"],
             "vehicles": ["h20_44", "my_truck.toml"]},
    "road": {"class": "C", "dx": 0.1},                  # the default approach (run-in rule)
    "bridge": {"type": "beam", "spans": [20.0], "EI": 3.0e10, "mass_per_length": 15000.0,
               "n_elements": 10, "damping": 0.02},
}


def _truck(folder: Path, body_mass: float) -> None:
    """A copy of the library H20-44 file with another body mass."""
    src = Path(library.__file__).with_name("data") / "h20_44.toml"
    text = src.read_text()
    text, n = re.subn(r"(?m)^mass = 17000\.0$", f"mass = {body_mass!r}", text)
    assert n == 1
    (folder / "my_truck.toml").write_text(text)


def _study(folder: Path, body_mass: float = 17000.0, **grid) -> Study:
    _truck(folder, body_mass)
    d = copy.deepcopy(BASE)
    d["grid"].update(grid)
    return Study.from_dict(d, base_dir=folder)


def _task(st: Study, sample: int = 0, speed: float = 20.0, vehicle: str = "h20_44",
          lane: float | None = None):
    return next(t for t in st.tasks() if t.sample == sample and t.speed == speed
                and t.vehicle == vehicle and (lane is None or t.lane == lane))


def _same_road(a, b) -> None:
    for name in ("x", "y", "z"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


@pytest.fixture()
def folders(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    return tmp_path / "a", tmp_path / "b"


def test_another_vehicles_mass_leaves_the_road_and_the_result_unchanged(folders):
    a = _study(folders[0])
    b = _study(folders[1], body_mass=25000.0)
    br = study_bridge(a)
    for s in (0, 1):
        _same_road(road_for(a, _task(a, s), br), road_for(b, _task(b, s), br))
    assert simulate_task(a, _task(a)) == simulate_task(b, _task(b))
    # the edited vehicle itself runs on a road of the same frame
    ra, rb = (road_for(st, _task(st, vehicle="my_truck.toml"), br) for st in (a, b))
    _same_road(ra, rb)              # same wheel paths and seed: the same road


def test_the_speed_list_leaves_the_road_unchanged(folders):
    a = _study(folders[0])
    b = _study(folders[1], speeds=[20.0, 35.0])     # a faster top speed: a longer run-in
    br = study_bridge(a)
    _same_road(road_for(a, _task(a), br), road_for(b, _task(b), br))
    assert study_approach(a) == study_approach(b) == APPROACH_BOUND
    assert simulate_task(a, _task(a)) == simulate_task(b, _task(b))


def test_an_added_lane_leaves_the_road_unchanged(folders):
    a = _study(folders[0], lane_offsets=[0.0])
    b = _study(folders[1], lane_offsets=[0.0, 1.83])
    br = study_bridge(a)
    ra, rb = road_for(a, _task(a, lane=0.0), br), road_for(b, _task(b, lane=0.0), br)
    _same_road(ra, rb)
    np.testing.assert_allclose(ra.y, [-0.915, 0.915])   # the task's own wheel paths only
    # the other lane: the same random numbers at its own paths (common random numbers;
    # the isotropic coherence depends on the distance only, so the lines coincide)
    r2 = road_for(b, _task(b, lane=1.83), br)
    np.testing.assert_allclose(r2.y, [0.915, 2.745])
    np.testing.assert_array_equal(r2.z, ra.z)


def test_the_frame_is_fixed_by_the_bridge_and_road_table(folders):
    st = _study(folders[0])
    br = study_bridge(st)
    x0, length = road_frame(st, br)
    assert (x0, length) == (-ROAD_LEAD, ROAD_LEAD + APPROACH_BOUND + 20.0 + ROAD_RUN_OUT)
    road = road_for(st, _task(st), br)
    assert road.x[0] == -ROAD_LEAD
    assert road.x[-1] == pytest.approx(x0 + length, abs=1e-9)
    d = copy.deepcopy(BASE)
    d["road"]["approach"] = 30.0
    given = Study.from_dict(d, base_dir=folders[0])
    assert road_frame(given, br) == (-ROAD_LEAD, ROAD_LEAD + 30.0 + 20.0 + ROAD_RUN_OUT)


def test_a_run_in_beyond_the_bound_is_refused(tmp_path):
    shutil.copy(Path(library.__file__).with_name("data") / "flm4_lorry3.toml", tmp_path)
    d = copy.deepcopy(BASE)
    d["grid"].update(vehicles=["flm4_lorry3.toml"], speeds=[60.0])  # run-in ~477 m
    st = Study.from_dict(d, base_dir=tmp_path)
    with pytest.raises(StudyError, match=r"set \[road\] approach >= \d+"):
        check_models(st)
    d["road"]["approach"] = 480.0                     # the user's own frame
    check_models(Study.from_dict(d, base_dir=tmp_path))


def test_a_platoon_beyond_the_run_out_is_refused(tmp_path):
    d = copy.deepcopy(BASE)
    d["grid"].pop("vehicles")
    d["road"]["approach"] = 500.0
    d["vehicles"] = [{"type": "h20_44", "start": 450.0}, {"type": "h20_44", "start": 0.0}]
    with pytest.raises(StudyError, match="beyond the road frame's end"):
        check_models(Study.from_dict(d, base_dir=tmp_path))
