"""The two front doors (`vbi run` scenarios, `vbi study` files) on the user's own inputs.

Both read their models through vbi_backends.builders: the same key names, paths
resolved against the file that names them, the user's vehicle / road / fit files,
a fingerprint that covers every input a task reads, resource guards.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

import roadsurf as rs
import vbi_backends as vbi
from vbi_backends import builders
from vbi_backends.builders import wheel_paths
from vbi_backends.scenario_io import load_scenario, scenario_from_dict
from vbi_backends.study import StudyError, load_study, read_metrics, run_study, simulation
from vbi_backends.study.plan import study_bridge, study_vehicles

ROOT = Path(__file__).resolve().parents[1]

TRUCK = """
name = "my truck"
[[body]]
name = "body"
mass = {mass}
x = -2.0
pitch_inertia = 4.0e4
[[body]]
name = "front_axle"
mass = 600.0
x = 0.0
[[body]]
name = "rear_axle"
mass = 900.0
x = -4.0
[[spring]]
a = "body"
b = "front_axle"
x = 0.0
k = 4.0e5
c = 2.0e4
[[spring]]
a = "body"
b = "rear_axle"
x = -4.0
k = 6.0e5
c = 3.0e4
[[wheel]]
body = "front_axle"
x = 0.0
kt = 1.5e6
[[wheel]]
body = "rear_axle"
x = -4.0
kt = 3.0e6
"""

STUDY = """
[study]
name = "mine"
seed = 5
samples = 1
[grid]
speeds = [20.0]
descriptions = {descriptions}
backends = ["vertical"]
[road]
class = "C"
dx = 0.1
approach = 10.0
[bridge]
type = "beam"
spans = [15.0]
EI = 2.0e10
mass_per_length = 12000.0
n_elements = 8
damping = 0.02
[vehicle]
file = "vehicles/truck.toml"
[outputs]
quantities = ["daf_deflection", "max_contact_force"]
"""


def write_study(folder: Path, mass: float = 20000.0,
                descriptions: str = '["isotropic"]') -> Path:
    (folder / "vehicles").mkdir(exist_ok=True)
    (folder / "vehicles" / "truck.toml").write_text(TRUCK.format(mass=mass))
    p = folder / "study.toml"
    p.write_text(STUDY.format(descriptions=descriptions))
    return p


def run(study, out, **kw):
    with ThreadPoolExecutor(1) as ex:            # in-process: fast, same results
        return run_study(study, out, executor=ex, progress=False, figures=False, **kw)


# ----------------------------------------------------------------------------
# item 2: stale results
# ----------------------------------------------------------------------------

def test_edited_vehicle_file_is_a_different_study(tmp_path):
    src = tmp_path / "def"
    src.mkdir()
    path = write_study(src)
    first = run(load_study(path), tmp_path / "out")
    assert first.n_ok == 1
    force0 = read_metrics(tmp_path / "out")["max_contact_force"][0]
    (src / "vehicles" / "truck.toml").write_text(TRUCK.format(mass=30000.0))
    edited = load_study(path)
    with pytest.raises(StudyError, match="holds a different study"):
        run(edited, tmp_path / "out")
    again = run(edited, tmp_path / "out", force=True)
    assert again.n_skipped == 0 and again.n_ok == 1          # recomputed, not kept
    force1 = read_metrics(tmp_path / "out")["max_contact_force"][0]
    # the static rear-axle load alone grows by about 10 kN x 9.81 x (share ~ 0.5): the
    # contact force must move by several kN, far above any round-off
    assert force1 - force0 > 1.0e4


def test_fingerprint_covers_every_input_a_task_reads(tmp_path):
    path = write_study(tmp_path)
    base = load_study(path).fingerprint
    assert load_study(path).fingerprint == base                      # deterministic
    (tmp_path / "vehicles" / "truck.toml").write_text(TRUCK.format(mass=20000.0) + "\n# c\n")
    assert load_study(path).fingerprint != base                      # file content
    st = load_study(path)
    inputs = st.inputs_dict()
    assert set(inputs) == {"files", "vehicles", "spectrum", "task", "versions"}
    assert inputs["task"]["name"] == "vbi_backends.study.tasks:simulate_task"
    assert inputs["versions"]["vbi_backends"] == vbi.__version__
    # a built-in vehicle is covered by its resolved parameters
    a = load_study(path).with_overrides(samples=2)
    assert a.fingerprint == load_study(path).fingerprint             # grid growth: same


# ----------------------------------------------------------------------------
# item 3: paths resolve against the file that names them
# ----------------------------------------------------------------------------

def test_study_paths_resolve_against_the_study_file(tmp_path, monkeypatch):
    folder = tmp_path / "project"
    folder.mkdir()
    write_study(folder)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    st = load_study("../project/study.toml")        # relative to the working directory
    assert st.base_dir == str(folder)
    veh, _, _ = study_vehicles(st)[0]
    assert veh.name == "my truck"
    assert run(st, elsewhere / "out").n_ok == 1


def test_scenario_and_study_share_one_resolver(tmp_path, monkeypatch):
    write_study(tmp_path)
    sc_file = tmp_path / "sc.toml"
    sc_file.write_text('[bridge]\ntype = "beam"\nspans = [15.0]\nn_elements = 8\n'
                       '[vehicle]\nfile = "vehicles/truck.toml"\nspeed = 20.0\n')
    monkeypatch.chdir(tmp_path / "vehicles")        # a cwd where the relative path is wrong
    sc, _, _ = load_scenario(sc_file)
    assert sc.passes[0].vehicle.name == "my truck"
    assert builders.resolve_path("a/b.toml", tmp_path, "x") == tmp_path / "a" / "b.toml"
    assert builders.resolve_path(str(tmp_path / "c.toml"), "/nowhere", "x") == \
        tmp_path / "c.toml"


# ----------------------------------------------------------------------------
# one builder layer
# ----------------------------------------------------------------------------

def test_both_doors_build_the_same_models_from_the_same_keys(tmp_path):
    path = write_study(tmp_path)
    st = load_study(path)
    bridge_table = dict(st.bridge)
    sc, _, _ = scenario_from_dict({"bridge": bridge_table,
                                   "vehicle": {"file": "vehicles/truck.toml", "speed": 20.0}},
                                  tmp_path, "sc")
    br_study = study_bridge(st)
    # contract (one machine): one builder, the same keys -> the same bits
    np.testing.assert_array_equal(sc.bridge.K.toarray(), br_study.K.toarray())
    np.testing.assert_array_equal(sc.bridge.C.toarray(), br_study.C.toarray())
    v_study = study_vehicles(st)[0][0]
    assert builders.vehicle_digest(sc.passes[0].vehicle) == builders.vehicle_digest(v_study)


@pytest.mark.parametrize("table, match", [
    ({"type": "truss"}, r"type must be one of 'beam'"),
    ({"type": "beam", "spans": "25"}, r"spans must be a number .* not text"),
    ({"type": "beam", "damping": 5.0}, r"damping ratio must be in \[0, 1\)"),
    ({"type": "beam", "bogus": 1}, r"unknown key 'bogus'"),
])
def test_bridge_tables_are_checked_once_for_both_doors(table, match):
    with pytest.raises(ValueError, match=match):
        builders.build_bridge(table)
    with pytest.raises(ValueError, match=match):
        scenario_from_dict({"bridge": table, "vehicle": {"type": "h20_44", "speed": 20.0}})


def test_vehicle_type_errors_list_only_real_vehicle_types():
    with pytest.raises(ValueError) as err:
        scenario_from_dict({"bridge": {"type": "beam"},
                            "vehicle": {"type": "build", "speed": 20.0}})
    allowed, _, got = str(err.value).partition("; got ")
    assert got == "'build'"
    for name in builders.VEHICLE_TYPES:
        assert repr(name) in allowed
    for helper in ("'build'", "'from_dict'", "'available'", "'Vehicle'"):   # helpers: not types
        assert helper not in allowed


def test_vehicle_file_not_found_says_so(tmp_path):
    with pytest.raises(ValueError, match="not found"):
        vbi.vehicles.load(tmp_path / "nosuch.toml")
    with pytest.raises(ValueError, match="not found"):
        vbi.vehicles.load("nosuch.toml")


# ----------------------------------------------------------------------------
# item 6: a coherence fit file as a scenario's coherence and a study description
# ----------------------------------------------------------------------------

def fit_file(path: Path) -> rs.CoherenceFit:
    """`roadsurf fit-coherence -o` output (exp-power: a model bounded by 1 for any fit)."""
    from roadsurf.cli import main as roadsurf_main

    path.parent.mkdir(parents=True, exist_ok=True)
    assert roadsurf_main(["fit-coherence", "--class", "C", "--b", "1.83", "--model",
                          "exp-power", "-o", str(path)]) == 0
    return rs.CoherenceFit.from_json(path.read_text())


def test_coherence_fit_file_in_a_scenario(tmp_path, monkeypatch, capsys):
    fit = fit_file(tmp_path / "fits" / "fit.json")
    sc_file = tmp_path / "sc.toml"
    sc_file.write_text('backend = "planar"\n[bridge]\ntype = "beam"\nspans = [15.0]\n'
                       'n_elements = 8\n[vehicle]\ntype = "h20_44"\nspeed = 20.0\n'
                       '[settings]\napproach = 12.0\n'
                       '[road]\nclass = "C"\nseed = 3\ndx = 0.05\ncoherence = "fits/fit.json"\n')
    monkeypatch.chdir(tmp_path / "fits")         # the path is relative to the scenario file
    sc, _, _ = load_scenario(sc_file)
    ref = rs.tracks(rs.ISO8608("C"), [-0.915, 0.915], sc.road.length, 0.05, coherence=fit,
                    seed=3)
    np.testing.assert_array_equal(sc.road.z, ref.z)            # the fitted coherence, exactly
    iso = rs.tracks(rs.ISO8608("C"), [-0.915, 0.915], sc.road.length, 0.05, seed=3)
    assert not np.array_equal(sc.road.z[1], iso.z[1])          # ... not the default one
    (tmp_path / "fits" / "fit.json").write_text("{}")
    with pytest.raises(ValueError, match=r"fit.json' is not a coherence fit file"):
        load_scenario(sc_file)


def test_coherence_fit_file_as_a_study_description(tmp_path):
    fit = fit_file(tmp_path / "fit.json")
    path = write_study(tmp_path, descriptions='["isotropic", "fit.json"]')
    st = load_study(path)
    assert st.descriptions == ("isotropic", "fit.json")
    task = next(t for t in st.tasks() if t.description == "fit.json")
    br = study_bridge(st)
    road = simulation.road_for(st, task, br)
    paths = wheel_paths(study_vehicles(st)[0][0], 0)
    ref = rs.tracks(rs.ISO8608("C"), paths, road.length, 0.1, coherence=fit,
                    seed=task.seed_sequence(st.seed))
    np.testing.assert_array_equal(road.z, ref.z)
    before = st.fingerprint
    fit_file(tmp_path / "fit.json")                     # rewritten with the same content
    assert load_study(path).fingerprint == before
    text = (tmp_path / "fit.json").read_text().replace('"kind"', '"kind" ', 1)
    (tmp_path / "fit.json").write_text(text)            # edited: another study
    assert load_study(path).fingerprint != before
    (tmp_path / "fit.json").unlink()
    with pytest.raises(StudyError, match=r"fit\.json' not found"):
        load_study(path)
    (tmp_path / "study.toml").write_text(STUDY.format(descriptions='["isotropc"]'))
    with pytest.raises(StudyError, match=r"unknown description 'isotropc'.*coherence fit"):
        load_study(path)


# ----------------------------------------------------------------------------
# item 8: huge crossings are refused before anything is allocated
# ----------------------------------------------------------------------------

def test_crossing_estimate_matches_the_run_and_bounds_its_memory():
    from vbi_backends.resources import estimate_crossing

    br = vbi.bridges.beam(spans=[20.0], EI=3e10, mass_per_length=1.5e4, n_elements=10)
    sc = vbi.Scenario(bridge=br, vehicle=vbi.vehicles.h20_44(), speed=20.0, approach=15.0,
                      output_points=[5.0])
    est = estimate_crossing(sc)
    res = vbi.simulate(sc, "planar")
    assert est.steps == len(res.t)                      # the backends' own step rule
    stored = sum(np.asarray(getattr(res, k)).nbytes for k in (
        "t", "wheel_x", "wheel_y", "on_deck", "contact_force", "in_contact",
        "vehicle_displacement", "vehicle_acceleration", "displacement",
        "static_displacement", "moment", "static_moment"))
    # an upper bound of what the Result keeps (the solver's work arrays come on top),
    # not a gross overestimate
    assert stored <= est.bytes <= 5 * stored


def test_a_tiny_dt_is_refused_in_one_line_before_running(tmp_path, monkeypatch):
    monkeypatch.setenv("VBI_MEMORY_LIMIT", "2G")
    sc = tmp_path / "sc.toml"
    sc.write_text('[bridge]\ntype = "beam"\nspans = [25.0]\nn_elements = 10\n'
                  '[vehicle]\ntype = "h20_44"\nspeed = 20.0\n[settings]\ndt = 1e-8\n')
    from vbi_backends.cli import main

    out = tmp_path / "r.npz"
    assert main(["run", str(sc), "-o", str(out)]) == 2 and not out.exists()
    sc2 = sc.with_name("road.toml")
    sc2.write_text(sc.read_text() + '[road]\nclass = "C"\n')      # refused before the road
    with pytest.raises(ValueError, match=r"time steps .* the limit is 2 GiB \(set "
                                         r"VBI_MEMORY_LIMIT"):
        load_scenario(sc2)


def test_a_study_that_cannot_fit_is_refused_before_any_task(tmp_path, monkeypatch):
    path = write_study(tmp_path)
    text = path.read_text().replace("[outputs]", "[scenario]\ndt = 1e-8\n[outputs]")
    path.write_text(text)
    monkeypatch.setenv("VBI_MEMORY_LIMIT", "1G")
    with pytest.raises(StudyError, match=r"cannot run at 20 m/s: one crossing would need "
                                         r"1\.\d+e\+08 time steps"):
        run(load_study(path), tmp_path / "out")
    assert not (tmp_path / "out").exists()                   # nothing written
    slow = path.read_text().replace("dt = 1e-8", "").replace("[20.0]", "[0.2]")
    path.write_text(slow)
    monkeypatch.setenv("VBI_MEMORY_LIMIT", "1M")             # a configurable limit
    with pytest.raises(StudyError, match=r"cannot run at 0\.2 m/s.*limit is 1 MiB"):
        run(load_study(path), tmp_path / "out")


# ----------------------------------------------------------------------------
# builder argument checks (item 11)
# ----------------------------------------------------------------------------

@pytest.mark.parametrize("build", [
    lambda: vbi.bridges.beam(n_elements=10, damping=5.0),
    lambda: vbi.bridges.beam(n_elements=10, damping=(0.02, 1.0)),
    lambda: vbi.bridges.beam(n_elements=10, damping={"modal": 2.0}),
    lambda: vbi.bridges.slab(length=20.0, width=8.0, thickness=0.8, E=3e10, nu=0.2,
                             density=2500.0, mesh=(8, 4), damping=5.0),
    lambda: vbi.bridges.beam(n_elements=10).with_rayleigh_damping(5.0),
])
def test_damping_ratio_is_a_fraction_of_critical(build):
    with pytest.raises(ValueError, match=r"must be in \[0, 1\) \(fraction of critical"):
        build()


def test_text_where_a_number_is_expected_is_refused_in_files():
    with pytest.raises(ValueError, match=r"slab\) length must be a number"):
        builders.build_bridge({"type": "slab", "length": "20", "width": 8.0,
                               "thickness": 0.8, "E": 3e10, "nu": 0.2, "density": 2500.0})
    with pytest.raises(ValueError, match=r"bumps\[0\] length must be a number"):
        scenario_from_dict({"bridge": {"type": "beam"},
                            "vehicle": {"type": "h20_44", "speed": 20.0},
                            "bumps": [{"x": 40.0, "height": 0.01, "length": "0.5"}]})
    with pytest.raises(ValueError, match=r"speed must be a speed in m/s"):
        scenario_from_dict({"bridge": {"type": "beam"},
                            "vehicle": {"type": "h20_44", "speed": "20"}})


def test_bridge_matrix_files_resolve_against_the_study_and_are_fingerprinted(
        tmp_path, monkeypatch):
    import scipy.io

    path = write_study(tmp_path)
    beam = vbi.bridges.beam(spans=[15.0], EI=2.0e10, mass_per_length=12000.0, n_elements=8)
    (tmp_path / "fe").mkdir()
    scipy.io.mmwrite(str(tmp_path / "fe" / "M.mtx"), beam.M)
    scipy.io.mmwrite(str(tmp_path / "fe" / "K.mtx"), beam.K)
    table = ('[bridge]\ntype = "from_matrices"\nM = "fe/M.mtx"\nK = "fe/K.mtx"\n'
             f"coordinates = {beam.x_nodes.tolist()}\n"
             f"deck_dofs = {beam.dof_map[:, 0].tolist()}\n")
    text = path.read_text()
    head, rest = text.split("[bridge]")
    path.write_text(head + table + "[vehicle]" + rest.split("[vehicle]")[1])
    monkeypatch.chdir(tmp_path / "vehicles")
    st = load_study(path)
    br = study_bridge(st)
    f_imported = br.eigen(2)[0]
    np.testing.assert_allclose(f_imported, beam.eigen(2)[0], rtol=1e-10)   # same matrices
    before = st.fingerprint
    scipy.io.mmwrite(str(tmp_path / "fe" / "K.mtx"), 1.21 * beam.K)         # stiffer deck
    st2 = load_study(path)
    assert st2.fingerprint != before
    # the per-process model cache is keyed by the file content too: f scales with sqrt(K)
    np.testing.assert_allclose(study_bridge(st2).eigen(2)[0], 1.1 * f_imported,
                               rtol=1e-10)


def test_study_bump_with_text_length_is_refused_before_running(tmp_path):
    path = write_study(tmp_path)
    path.write_text(path.read_text() + '[[bumps]]\nx = 5.0\nheight = 0.01\nlength = "0.5"\n')
    with pytest.raises(StudyError, match=r"bumps\[0\] length must be a number"):
        run(load_study(path), tmp_path / "out")
    assert not (tmp_path / "out").exists()


# ----------------------------------------------------------------------------
# property: tracks -> file -> vbi road file, and invalid files -> ValueError only
# ----------------------------------------------------------------------------

try:
    from hypothesis import given, settings
    from hypothesis import strategies as st
except ImportError:  # pragma: no cover - hypothesis is a dev extra
    given = None

if given is not None:
    @settings(max_examples=12, deadline=None)
    @given(offsets=st.lists(st.floats(-3.0, 3.0), min_size=1, max_size=3),
           length=st.floats(5.0, 40.0), seed=st.integers(0, 2**31),
           suffix=st.sampled_from([".npz", ".csv", ".json"]))
    def test_any_roadsurf_tracks_file_reads_back_as_a_road(tmp_path_factory, offsets, length,
                                                           seed, suffix):
        ys = sorted({round(y, 3) for y in offsets})
        tr = rs.tracks(rs.ISO8608("C"), ys, length, 0.1, seed=seed)
        path = tmp_path_factory.mktemp("t") / f"t{suffix}"
        tr.save(path)
        road = builders.read_road_file(path)
        np.testing.assert_array_equal(road.y, tr.y)
        np.testing.assert_array_equal(road.x, tr.x)
        np.testing.assert_array_equal(road.z, tr.z)       # text files keep 17 digits: exact

    @settings(max_examples=25, deadline=None)
    @given(content=st.binary(max_size=200),
           suffix=st.sampled_from([".npz", ".csv", ".json", ".crg"]))
    def test_a_garbage_road_file_is_a_value_error_naming_the_file(tmp_path_factory, content,
                                                                  suffix):
        path = tmp_path_factory.mktemp("g") / f"garbage{suffix}"
        path.write_bytes(content)
        try:
            road = builders.read_road_file(path)
        except ValueError as exc:              # never another exception type
            assert str(path) in str(exc)
        else:                                  # only a valid road may come back
            assert np.all(np.diff(np.asarray(road.x)) > 0)
