"""Study definitions: TOML parsing, strict validation, the task grid, paired seeds."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from vbi_backends.builders import METRICS
from vbi_backends.study import DESCRIPTIONS, Study, StudyError, demo_study_path, load_study
from vbi_backends.study.definition import DEFAULT_QUANTITIES

BASE = {
    "study": {"name": "t", "seed": 11, "samples": 3},
    "grid": {"speeds": [10.0, 25.0], "descriptions": ["identical", "isotropic"],
             "backends": ["planar", "vertical"]},
    "road": {"class": "C", "dx": 0.1},
    "bridge": {"type": "beam", "spans": [25.0]},
    "vehicle": {"type": "h20_44"},
    "task": {"function": "vbi_backends.study.tasks:synthetic_task"},
}


def make(**changes):
    d = copy.deepcopy(BASE)
    for path, v in changes.items():
        sec, _, key = path.partition("__")
        if key:
            d.setdefault(sec, {})[key] = v
        else:
            d[sec] = v
    return Study.from_dict(d)


def test_demo_study_loads_and_is_small():
    st = load_study(None)
    assert st.source == str(demo_study_path())
    assert 1 <= st.n_tasks <= 1000          # ~0.1 s per crossing: about a minute on 2 cores
    assert set(st.descriptions) <= set(DESCRIPTIONS)
    assert st.reference in st.descriptions


def test_grid_order_keys_and_count():
    st = make()
    tasks = st.tasks()
    assert len(tasks) == st.n_tasks == 3 * 2 * 2 * 2
    assert tasks == sorted(tasks)
    assert len({t.key for t in tasks}) == len(tasks)
    assert tasks[0].key == "0|10.0|identical|planar"
    assert tasks[-1].key == "2|25.0|isotropic|vertical"


def test_paired_seeds_depend_on_sample_only():
    st = make()
    states = {}
    for t in st.tasks():
        draw = np.random.default_rng(t.seed_sequence(st.seed)).random(3)
        states.setdefault(t.sample, draw)
        np.testing.assert_array_equal(states[t.sample], draw)   # same road in every cell
    assert not np.array_equal(states[0], states[1])
    # sample i is the i-th child of the study seed
    child = np.random.SeedSequence(11).spawn(3)[2]
    t2 = st.tasks()[-1]
    assert t2.seed_sequence(11).generate_state(4).tolist() == child.generate_state(4).tolist()


def test_fingerprint_ignores_grid_but_not_physics():
    a = make()
    assert make(study__samples=10).fingerprint == a.fingerprint
    assert make(grid__speeds=[10.0, 25.0, 30.0]).fingerprint == a.fingerprint
    assert make(study__seed=12).fingerprint != a.fingerprint
    assert make(road__class="D").fingerprint != a.fingerprint


def test_metric_names_with_points():
    st = make(outputs={"quantities": ["daf_deflection", "dlc"], "points": ["midspan", 6.25]})
    assert st.metric_names == ("daf_deflection", "daf_deflection@6.25m", "dlc")
    # every metric but the body rotations, which are asked for by name
    assert make().metric_names == DEFAULT_QUANTITIES
    assert set(METRICS) - set(DEFAULT_QUANTITIES) == {"body_roll_acc_rms", "body_pitch_acc_rms",
                                                      "element_moment"}


@pytest.mark.parametrize(("changes", "match"), [
    ({"colour": {}}, "unknown key 'colour'"),
    ({"grid__step": 1}, r"\[grid\]: unknown key 'step'"),
    ({"study__sample": 3}, r"\[study\]: unknown key 'sample'"),
    ({"road__klass": "C"}, r"\[road\]: unknown key 'klass'"),
    ({"grid__speeds": []}, "speeds must not be empty"),
    ({"grid__descriptions": []}, "descriptions must not be empty"),
    ({"grid__backends": []}, "backends must not be empty"),
    ({"grid__descriptions": ["identical", "wavy"]}, "unknown description 'wavy'"),
    ({"grid__backends": ["planar", "warp-drive"]}, "unknown backend 'warp-drive'"),
    ({"grid__speeds": [10.0, -1.0]}, r"speeds\[1\] must be a finite speed >= 0.1 m/s"),
    ({"grid__speeds": [10.0, 1e-6]}, r"speeds\[1\] must be a finite speed >= 0.1 m/s"),
    ({"scenario__dt": -1e-3}, r"\[scenario\] dt must be a finite number > 0"),
    ({"grid__speeds": [10.0, 10.0]}, "listed twice"),
    ({"study__samples": 0}, "samples must be an integer >= 1; got 0"),
    ({"study__samples": 2.5}, "samples must be an integer"),
    ({"study__seed": -1}, "seed must be an integer >= 0"),
    ({"summary": {"reference": "surface"}}, "reference must be one of the study's"),
    ({"summary": {"confidence": 1.5}}, r"confidence must be in \(0, 1\)"),
    ({"summary": {"reference_backend": "modal"}}, "reference_backend must be one of"),
    ({"outputs": {"quantities": ["daf"]}}, "unknown quantity 'daf'"),
    ({"outputs": {"points": ["quarter"]}}, "points"),
    ({"task": {"function": "no_such_module_xyz:f"}}, "cannot be imported"),
    ({"road": {"class": "Z"}}, "road_class must be one of"),
    ({"road": {"class": "C", "gd0": 1e-4}}, "exactly one of"),
    ({"backend_options": {"modal": {"n_modes": 3}}}, "not one of the study's backends"),
    ({"bridge": {"spans": [25.0]}}, r"\[bridge\] type is required"),
])
def test_bad_study_is_refused_with_a_clear_message(changes, match):
    with pytest.raises(StudyError, match=match):
        make(**changes)


def test_missing_table_and_bad_toml(tmp_path):
    d = copy.deepcopy(BASE)
    del d["grid"]
    with pytest.raises(StudyError, match=r"missing table \[grid\]"):
        Study.from_dict(d)
    p = tmp_path / "bad.toml"
    p.write_text("[study\nname = 1\n")
    with pytest.raises(StudyError, match="not valid TOML"):
        load_study(p)


def test_overrides_revalidate():
    st = make()
    assert st.with_overrides(samples=7).samples == 7
    with pytest.raises(StudyError, match="samples must be an integer >= 1"):
        st.with_overrides(samples=0)
    with pytest.raises(StudyError, match="cannot override"):
        st.with_overrides(bridge={})


def _needs(study_backends):
    import vbi_backends as vbi

    missing = sorted(set(study_backends) - set(vbi.backends()))
    if missing:
        pytest.skip(f"backends {missing} are not available in this installation")


@pytest.mark.parametrize("name", ["demo.toml", "fidelity.toml"])
def test_shipped_studies_are_valid_and_runnable(name):
    from vbi_backends.study.definition import tomllib
    from vbi_backends.study.simulation import check_models

    path = demo_study_path().with_name(name)
    _needs(tomllib.loads(path.read_text())["grid"]["backends"])
    st = load_study(path)
    check_models(st)          # bridge, vehicle, backend options, time step, dx
    assert st.n_tasks == (st.samples * len(st.speeds) * len(st.descriptions)
                          * len(st.backends))


def test_the_documented_study_file_is_valid(tmp_path):
    """The TOML example of docs/studies.md (minus its hypothetical [task]) validates."""
    import re
    from pathlib import Path

    from vbi_backends.study.definition import tomllib
    from vbi_backends.study.simulation import check_models

    doc = (Path(__file__).parents[1] / "docs" / "studies.md").read_text()
    block = re.search(r"```toml\n(.*?)```", doc, re.S).group(1)
    block = block.split("[task]")[0]
    data = tomllib.loads(block)
    _needs(data["grid"]["backends"])
    p = tmp_path / "doc.toml"
    p.write_text(block)
    st = load_study(p)
    check_models(st)
    assert st.metric_names[:2] == ("daf_deflection", "daf_deflection@6.25m")
    assert st.bumps == ({"x": 40.0, "height": 0.02, "length": 0.5},)


# ---- [grid] tyres and the fit description ----------------------------------------------
def test_tyre_dimension_keys_index_and_values():
    st = make(grid__tyres=["point", "vehicle", [0.254, 0.508]])
    tasks = st.tasks()
    assert st.n_tasks == len(tasks) == 3 * 2 * 2 * 2 * 3
    assert st.tyre_axis == ("point", "vehicle", "0.254x0.508")
    assert st.reference_tyre == "point"
    assert tasks[0].key == "0|10.0|identical|planar|point"
    assert tasks[2].key == "0|10.0|identical|planar|0.254x0.508"
    assert tasks[2].index == (0, 0, 0, 0, 2) and tasks[2].extra_letters == "t"
    assert [st.tyre_patch(t) for t in tasks[:3]] == ["point", "vehicle", (0.254, 0.508)]
    assert "x 3 tyre models = 72 tasks" in st.grid_text()
    assert len({t.key for t in tasks}) == len(tasks) and tasks == sorted(tasks)
    # round trip through the tables; the tyre grid is part of the physics (road margins)
    again = Study.from_dict(st.to_dict())
    assert again.tyres == st.tyres and again.tasks() == tasks
    assert st.physics_dict()["tyre_grid"] == ["point", "vehicle", [0.254, 0.508]]
    # with the vehicle grid too: (vehicle, lane, tyre) indices after the four
    vt = make(grid__tyres=["point", "vehicle"], grid__lane_offsets=[0.0, 1.0])
    t = vt.tasks()[3]
    assert t.index == (0, 0, 0, 0, 0, 1, 1) and t.extra_letters == "alt"
    assert t.key == "0|10.0|identical|planar||1.0|vehicle"
    # a study without the dimension keeps its keys and its one [scenario] tyre model
    old = make(scenario={"tyre_patch": "vehicle"})
    assert old.tasks()[0].key == "0|10.0|identical|planar" and old.tyre_axis == ("",)
    assert old.tyre_patch(old.tasks()[0]) == "vehicle"


@pytest.mark.parametrize("tyres, match", [
    ([], "must not be empty"),
    (["round"], r"tyres\[0\] must be 'point', 'vehicle' or \[length, width\]"),
    ([[0.2]], r"tyres\[0\]"),
    ([[0.2, -0.1]], r"tyres\[0\]"),
    ([[True, 0.1]], r"tyres\[0\]"),
    (["point", "point"], "listed twice"),
    (["point", [0.254, 0.508], [0.254, 0.508]], "listed twice"),
])
def test_tyre_dimension_bad_input(tyres, match):
    with pytest.raises(StudyError, match=match):
        make(grid__tyres=tyres)


def test_tyre_dimension_refuses_a_second_tyre_model_and_a_bad_reference():
    with pytest.raises(StudyError, match=r"\[scenario\] tyre_patch and \[grid\] tyres"):
        make(grid__tyres=["point"], scenario={"tyre_patch": "vehicle"})
    with pytest.raises(StudyError, match=r"\[scenario\] envelopment and \[grid\] tyres"):
        make(grid__tyres=["point"], scenario={"envelopment": 0.2})
    with pytest.raises(StudyError, match="reference_tyre must be one of"):
        make(grid__tyres=["point", "vehicle"], summary={"reference_tyre": "0.2x0.2"})
    st = make(grid__tyres=["point", "vehicle"], summary={"reference_tyre": "vehicle"})
    assert st.reference_tyre == "vehicle"


def test_fit_description_and_its_model():
    from vbi_backends.study.definition import fit_model

    st = make(grid__descriptions=["isotropic", "fit", "fit:exp-power"],
              fit={"model": "rational"})
    assert st.descriptions == ("isotropic", "fit", "fit:exp-power")
    assert fit_model("fit", st.fit) == "rational"
    assert fit_model("fit:exp-power", st.fit) == "exp-power"
    assert fit_model("fit", {}) == "bessel"                   # the default model
    assert Study.from_dict(st.to_dict()).fit == {"model": "rational"}
    with pytest.raises(StudyError, match=r"unknown coherence model 'nope'; allowed: 'bessel'"):
        make(grid__descriptions=["fit:nope"])
    with pytest.raises(StudyError, match=r"\[fit\] model: unknown coherence model"):
        make(grid__descriptions=["fit"], fit={"model": "gauss"})
    with pytest.raises(StudyError, match=r"\[fit\]: unknown key 'w'"):
        make(grid__descriptions=["fit"], fit={"w": 2.0})
    with pytest.raises(StudyError, match=r"\[fit\] is only used by the 'fit' description"):
        make(fit={"model": "bessel"})


def test_summary_error_band_and_margins_tables():
    st = make(summary={"error_band": {"daf_deflection": 0.001},
                       "margins": {"body_acc_rms": 0.01}})
    assert st.error_band == {"daf_deflection": 0.001} and st.margins == {"body_acc_rms": 0.01}
    with pytest.raises(StudyError, match=r"error_band: unknown quantity 'daf'"):
        make(summary={"error_band": {"daf": 0.001}})
    with pytest.raises(StudyError, match=r"margins daf_moment must be a finite number >= 0"):
        make(summary={"margins": {"daf_moment": -1.0}})


def test_default_error_band():
    from vbi_backends.study.definition import default_error_band

    assert default_error_band("daf_deflection", 1.1) == 0.002
    assert default_error_band("daf_moment@3m", 1.1) == 0.002
    assert default_error_band("liftoff_count", 3.0) == 0.5
    assert default_error_band("max_contact_force", -1.0e5) == pytest.approx(200.0)


def test_overriding_the_fit_description_away_drops_its_table():
    st = make(grid__descriptions=["isotropic", "fit"], fit={"model": "rational"})
    assert st.with_overrides(descriptions=["isotropic"]).fit == {}
    assert st.with_overrides(samples=5).fit == {"model": "rational"}
