"""Regression tests of the vbi_backends defects a new user found (bad input, guards,
one-line errors). Each failed before its fix; all are fast (no crossing is simulated
unless stated) and every random input is seeded."""

from __future__ import annotations

import copy
import json
import sqlite3
import textwrap
import time
import warnings

import numpy as np
import pytest

import roadsurf as rs
import vbi_backends as vbi
from vbi_backends import builders
from vbi_backends.bridges import beam, slab
from vbi_backends.cli import main
from vbi_backends.scenario_io import load_scenario
from vbi_backends.study import Study, StudyError, StudyStore, run_study
from vbi_backends.vehicles import h20_44, hs20_44, sprung_mass

SEED = 20261222

SCENARIO = """
backend = "vertical"
bridge = {type = "beam", spans = [20.0], EI = 2e10, mass_per_length = 1e4, n_elements = 10}
vehicle = {type = "h20_44", speed = 20.0}
"""

SYNTH = {
    "study": {"name": "synthetic", "seed": 42, "samples": 3},
    "grid": {"speeds": [10.0, 20.0], "descriptions": ["identical", "isotropic"],
             "backends": ["planar"]},
    "road": {"class": "C"},
    "bridge": {"type": "beam", "spans": [25.0]},
    "vehicle": {"type": "h20_44"},
    "task": {"function": "vbi_backends.study.tasks:synthetic_task"},
}


def write(tmp_path, text, name="sc.toml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def one_error_line(capsys, argv) -> str:
    """Run ``vbi argv``: exit status 2, one line on stderr (no traceback)."""
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("vbi: error:"), err
    return err[0]


def small_beam():
    return beam(spans=[20.0], EI=2e10, mass_per_length=1e4, n_elements=10)


# ---- silently wrong ------------------------------------------------------------------
def test_one_road_offset_under_several_wheel_paths_is_refused(tmp_path, capsys):
    p = write(tmp_path, SCENARIO + '[road]\nclass = "C"\nseed = 1\noffsets = [0.0]\n')
    msg = one_error_line(capsys, ["run", str(p)])
    assert "offsets" in msg and "identical" in msg and "0.915" in msg


def test_one_road_offset_on_one_wheel_path_is_the_profile(tmp_path):
    text = SCENARIO.replace('type = "h20_44"', 'type = "sprung_mass"')
    sc, _, _ = load_scenario(
        write(tmp_path, text + '[road]\nclass = "C"\nseed = 1\noffsets = [0.0]\n'))
    assert isinstance(sc.road, rs.Profile)


def test_measured_offsets_must_be_right_then_left(tmp_path, capsys):
    pair = rs.tracks(rs.ISO8608("C"), offsets=[-0.9, 0.9], length=200.0, dx=0.1,
                     coherence="isotropic", seed=SEED)
    pair.save(tmp_path / "pair.erd")
    msg = one_error_line(capsys, ["measured", str(tmp_path / "pair.erd"), "--offsets", "1",
                                  "-1"])
    assert "y_right < y_left" in msg
    with pytest.raises(ValueError, match="y_right < y_left"):
        builders.read_measured(tmp_path / "pair.erd", [0.9, 0.9])


# ---- memory guards before the work --------------------------------------------------
def test_a_deck_too_large_is_refused_from_its_mesh_before_assembly(monkeypatch):
    monkeypatch.setenv("VBI_MEMORY_LIMIT", "2G")
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=r"mesh = \(400, 160\).*coarser mesh") as exc:
        vbi.bridges.girder_bridge(mesh=(400, 160))
    assert isinstance(exc.value, MemoryError)          # roadsurf's MemoryLimitError
    with pytest.raises(ValueError, match="coarser mesh"):
        slab(20.0, 8.0, 0.8, mesh=(2000, 800))
    # from the mesh alone: no assembly (that takes minutes at this size)
    assert time.perf_counter() - t0 < 2.0


def test_deck_estimate_bounds_the_measured_builds_from_below():
    """The estimate is a lower bound of the measured peak-RSS growth of the builds
    (resources.DECK_BYTES_PER_ENTRY: girder_bridge 60 x 24 85 MB, 120 x 48 386 MB; slab
    120 x 48 123 MB, 240 x 96 594 MB) and within 40 % of it."""
    from vbi_backends.resources import estimate_deck

    for mesh, dpn, measured_mb in [((60, 24), 6, 85), ((120, 48), 6, 386),
                                   ((120, 48), 3, 123), ((240, 96), 3, 594)]:
        est = estimate_deck(mesh, dpn).bytes / 2**20
        assert 0.6 * measured_mb < est <= measured_mb, (mesh, est)


def test_a_huge_grid_is_refused_at_once_even_in_a_dry_run(tmp_path, capsys):
    study = copy.deepcopy(SYNTH)
    study["study"]["samples"] = 10**12
    p = tmp_path / "s.toml"
    p.write_text(_toml(study))
    t0 = time.perf_counter()
    msg = one_error_line(capsys, ["study", str(p), "--dry-run", "-o", str(tmp_path / "o")])
    assert "4000000000000 tasks" in msg and "memory" in msg
    assert time.perf_counter() - t0 < 5.0
    with pytest.raises(StudyError, match="tasks would need"):
        run_study(Study.from_dict(study), tmp_path / "o")


def test_a_grid_too_large_for_the_disk_is_refused(tmp_path, monkeypatch):
    import shutil

    from vbi_backends.study import runner

    usage = shutil.disk_usage(tmp_path)
    monkeypatch.setattr(shutil, "disk_usage", lambda p: usage._replace(free=10_000))
    st = Study.from_dict(copy.deepcopy(SYNTH))
    with pytest.raises(StudyError, match="for its store"):
        runner.check_grid_size(st, tmp_path / "new" / "folder")
    runner.check_grid_size(st)          # without a folder only the memory is checked


def _toml(d) -> str:
    lines = []
    for table, kv in d.items():
        lines.append(f"[{table}]")
        lines += [f"{k} = {json.dumps(v)}" for k, v in kv.items()]
    return "\n".join(lines) + "\n"


# ---- tracebacks -> one line ---------------------------------------------------------
def test_ctrl_c_in_vbi_run_is_one_line_exit_130_and_no_file(tmp_path, capsys, monkeypatch):
    """roadsurf.clitools.build_main turns Ctrl-C into one line and status 130."""
    p = write(tmp_path, SCENARIO)

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(vbi, "simulate", interrupted)
    try:
        status = main(["run", str(p), "-o", str(tmp_path / "r.npz")])
    except KeyboardInterrupt:
        pytest.fail("Ctrl-C escaped vbi's main (roadsurf.clitools.build_main catches it)")
    assert status == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "interrupted" in err[0]
    assert list(tmp_path.iterdir()) == [p]


def test_zero_road_dx_is_one_line(tmp_path, capsys):
    p = write(tmp_path, SCENARIO + '[road]\nclass = "C"\ndx = 0.0\n')
    assert "dx" in one_error_line(capsys, ["run", str(p)])


def test_a_full_disk_during_a_study_is_one_line_and_keeps_finished_tasks(tmp_path, capsys,
                                                                         monkeypatch):
    p = tmp_path / "s.toml"
    p.write_text(_toml(SYNTH))
    out = tmp_path / "out"
    real = StudyStore.record
    calls = []

    def record(self, task, outcome):
        if len(calls) == 5:
            raise sqlite3.OperationalError("database or disk is full")
        calls.append(task.key)
        real(self, task, outcome)

    monkeypatch.setattr(StudyStore, "record", record)
    msg = one_error_line(capsys, ["study", str(p), "-o", str(out), "--workers", "1",
                                  "--no-progress"])
    assert "disk is full" in msg and "5 tasks committed" in msg and "rerun" in msg
    monkeypatch.setattr(StudyStore, "record", real)
    st = Study.from_dict(copy.deepcopy(SYNTH), source=str(p))
    con = sqlite3.connect(out / "study.sqlite")
    assert {k for (k,) in con.execute("SELECT key FROM tasks WHERE status = 'ok'")} == set(calls)
    con.close()
    res = run_study(st, out, workers=1, write_outputs=False)   # resumes the rest
    assert res.n_skipped == 5 and res.n_ran == st.n_tasks - 5


def test_a_malformed_scheduler_address_is_refused_at_once(tmp_path, capsys):
    pytest.importorskip("distributed")
    p = tmp_path / "s.toml"
    p.write_text(_toml(SYNTH))
    t0 = time.perf_counter()
    msg = one_error_line(capsys, ["study", str(p), "-o", str(tmp_path / "o"),
                                  "--scheduler", "not a url", "--timeout", "30"])
    assert "not a Dask scheduler address" in msg
    assert time.perf_counter() - t0 < 10.0


def test_beam_supports_documented_forms():
    kv, kr = 1e6, 1e9
    one = beam(spans=[20.0], n_elements=10, supports=kv)       # one spec for every support
    both = beam(spans=[20.0], n_elements=10, supports=[(kv, 0.0), (kv, 0.0)])
    np.testing.assert_allclose(one.K.toarray(), both.K.toarray(), rtol=1e-14)
    pair = beam(spans=[10.0, 10.0], n_elements=10, supports=(kv, kr))
    each = beam(spans=[10.0, 10.0], n_elements=10, supports=[(kv, kr)] * 3)
    np.testing.assert_allclose(pair.K.toarray(), each.K.toarray(), rtol=1e-14)
    with pytest.raises(ValueError, match="ambiguous on one span"):
        beam(spans=[20.0], n_elements=10, supports=(kv, kr))
    with pytest.raises(ValueError, match="supports"):
        beam(spans=[20.0], n_elements=10, supports=None)


# ---- messages ------------------------------------------------------------------------
def test_binary_files_are_named(tmp_path, capsys):
    bad = tmp_path / "bin.toml"
    bad.write_bytes(b"\xff\xfe\x00binary")
    for cmd in (["run", str(bad)], ["study", str(bad), "--dry-run"]):
        msg = one_error_line(capsys, cmd)
        assert "bin.toml" in msg and "UTF-8" in msg
    with pytest.raises(ValueError, match=r"bin\.toml"):
        vbi.vehicles.load(bad)
    npz = tmp_path / "bin.npz"
    npz.write_bytes(b"\xff\xfe\x00binary")
    with pytest.raises(ValueError, match=r"bin\.npz.*not a Result file"):
        vbi.Result.from_npz(npz)


def test_a_tracks_file_is_not_a_result(tmp_path):
    t = rs.tracks(rs.ISO8608("C"), offsets=[-0.9, 0.9], length=50.0, dx=0.1, seed=SEED)
    t.save(tmp_path / "t.npz")
    with pytest.raises(ValueError, match="not a Result file"):
        vbi.Result.from_npz(tmp_path / "t.npz")


def test_output_points_text_names_the_key():
    with pytest.raises(ValueError, match=r"output_points\[0\] must be x or \(x, y\) in m"):
        vbi.Scenario(bridge=small_beam(), vehicle=sprung_mass(), speed=20.0,
                     output_points=["mid"])


def test_single_feature_or_pass_not_in_a_list():
    with pytest.raises(ValueError, match=r"bumps must be a list.*bumps=\[\.\.\.\]"):
        vbi.Scenario(bridge=small_beam(), vehicle=sprung_mass(), speed=20.0,
                     bumps=vbi.Bump(x=10.0, height=0.01, length=0.5))
    with pytest.raises(ValueError, match="passes must be a list"):
        vbi.Scenario(bridge=small_beam(), passes=vbi.VehiclePass(sprung_mass(), 20.0))


def test_run_study_without_an_output_folder():
    with pytest.raises(StudyError, match="out must be the output folder"):
        run_study(Study.from_dict(copy.deepcopy(SYNTH)), None)


def test_a_closed_pipe_is_quiet(capsys, monkeypatch):
    """roadsurf.clitools.build_main ends quietly with status 141 when stdout is closed."""
    import sys

    class Closed:
        def write(self, text):
            raise BrokenPipeError(32, "Broken pipe")

        def flush(self):
            raise BrokenPipeError(32, "Broken pipe")

        def fileno(self):
            raise ValueError("no file descriptor")

    monkeypatch.setattr(sys, "stdout", Closed())
    status = main(["backends"])
    assert status == 141
    assert capsys.readouterr().err == ""


# ---- silently accepted -> refused -----------------------------------------------------
def test_template_refuses_a_file(tmp_path, capsys):
    assert "--template" in one_error_line(capsys, ["study", str(tmp_path / "f.toml"),
                                                   "--template"])


def test_strings_and_flags_are_not_numbers():
    """Through roadsurf.checks (check_positive / check_finite_array refuse text and
    bools): these pass once those checks refuse strings."""
    with pytest.raises(ValueError, match="EI"):
        beam(EI="1e10")
    with pytest.raises(ValueError, match="Bump x"):
        vbi.Bump(x="40", height=0.01, length=0.5)
    with pytest.raises(ValueError, match="speed"):
        vbi.Scenario(bridge=small_beam(), vehicle=sprung_mass(), speed="20")


def test_flags_and_ranges_in_the_factories():
    with pytest.raises(ValueError, match="dual_tyres must be True or False"):
        h20_44(dual_tyres="yes")
    with pytest.raises(ValueError, match="rear_spacing"):
        hs20_44(rear_spacing="5")
    with pytest.raises(ValueError, match="n_elements"):
        beam(n_elements=20.0)
    b = vbi.Bump(x=40, height=0.01, length=1)
    assert isinstance(b.x, float) and isinstance(b.length, float)
    with pytest.raises(ValueError, match="y_min"):
        vbi.Bump(x=40.0, height=0.01, length=0.5, y_min=True)


def test_n_modes_above_the_dofs_warns_naming_the_cap():
    from vbi_backends.bridges import ModalBridge

    br = small_beam()
    with pytest.warns(UserWarning, match=f"n_modes = 100000 is more than the {br.n_dof} DOFs"):
        m = ModalBridge.from_bridge(br, n_modes=100000)
    assert m.n_modes == br.n_dof
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ModalBridge.from_bridge(br, n_modes=5)


def test_eurocode_curve_outside_its_categories():
    from vbi_backends import fatigue

    with pytest.raises(ValueError, match="detail_category"):
        fatigue.eurocode_curve(73)
    with pytest.raises(ValueError, match="gamma_mf"):
        fatigue.eurocode_curve(71, gamma_mf=1.5)
    with pytest.raises(ValueError, match="shear"):
        fatigue.eurocode_shear_curve(71)
    assert fatigue.eurocode_curve(71.0).reference_range == pytest.approx(71e6, rel=1e-15)


def test_result_suffix(tmp_path):
    res = vbi.simulate(vbi.Scenario(bridge=small_beam(), vehicle=vbi.vehicles.moving_force(1e5),
                                    speed=20.0), backend="vertical")
    with pytest.raises(ValueError, match=r"\.npz"):
        res.to_npz(tmp_path / "r.csv")
    assert not (tmp_path / "r.csv").exists()


def test_a_feature_off_the_road_is_refused():
    kw = dict(bridge=small_beam(), vehicle=sprung_mass(), speed=20.0)
    with pytest.raises(ValueError, match=r"bumps\[0\].*off the simulated road"):
        vbi.Scenario(**kw, bumps=[vbi.Bump(x=5000.0, height=0.01, length=0.5)])
    with pytest.raises(ValueError, match=r"bumps\[1\].*off the simulated road"):
        vbi.Scenario(**kw, bumps=[vbi.Bump(x=10.0, height=0.01, length=0.5),
                                  vbi.JointGap(x=-50.0, width=0.05, depth=0.01)],
                     tyre_patch=(0.2, 0.0))
    vbi.Scenario(**kw, bumps=[vbi.Bump(x=10.0, height=0.01, length=0.5)])


# ---- polish ----------------------------------------------------------------------------
def test_measured_psd_file_is_a_road_psd(tmp_path, capsys):
    pair = rs.tracks(rs.ISO8608("C"), offsets=[-0.9, 0.9], length=400.0, dx=0.1,
                     coherence="isotropic", seed=SEED)
    pair.save(tmp_path / "pair.erd")
    assert main(["measured", str(tmp_path / "pair.erd"), "--psd",
                 str(tmp_path / "psd.json")]) == 0
    capsys.readouterr()
    text = SCENARIO.replace('type = "h20_44"', 'type = "sprung_mass"')
    sc, _, _ = load_scenario(write(
        tmp_path, text + '[road]\npsd = "psd.json"\nseed = 1\ndx = 0.1\n'))
    written = rs.psd_from_dict(json.loads((tmp_path / "psd.json").read_text()))
    n = np.geomspace(*written.band, 7)
    np.testing.assert_allclose(builders.road_psd({"psd": written.to_dict()}).gd(n),
                               written.gd(n), rtol=1e-15)
    assert isinstance(sc.road, rs.Profile)
    study = copy.deepcopy(SYNTH)
    study["road"] = {"psd": "psd.json", "dx": 0.1}
    st = Study.from_dict(study, base_dir=tmp_path)
    assert st.road["psd"] == written.to_dict()          # the spectrum itself, not the path
    study["road"] = {"psd": "missing.json"}
    with pytest.raises(StudyError, match=r"missing\.json.*not found"):
        Study.from_dict(study, base_dir=tmp_path)


def test_deck_poisson_ratio_must_be_a_number_in_range():
    # a string or bool Poisson's ratio was a TypeError deep in the comparison
    for bad in ("0.2", True, 0.5, -1.0, float("nan")):
        with pytest.raises(ValueError, match="nu must be a number in"):
            vbi.bridges.slab(length=10.0, width=4.0, thickness=0.3, nu=bad, mesh=(4, 2))
