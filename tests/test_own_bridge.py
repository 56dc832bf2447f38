"""The worked example of docs/own_bridge.md, run from the page's own text: a user's
OpenSees deck through ``vbi run --forces`` and a small study with girder moments, and an
ospgrillage grillage; plus the refusals of the section-force options."""

from __future__ import annotations

import json
import re
import runpy
import shlex
from pathlib import Path

import numpy as np
import pytest

DOC = Path(__file__).resolve().parent.parent / "docs" / "own_bridge.md"
BLOCK = re.compile(r"<!-- (file: (?P<name>\S+)|(?P<kind>run|python)) -->\n```[a-z]*\n"
                   r"(?P<body>.*?)```", re.S)


def _doc_steps() -> tuple[dict[str, str], list[tuple[str, str]]]:
    """The page's files (name -> text) and its steps in order ((kind, text))."""
    files, steps = {}, []
    for m in BLOCK.finditer(DOC.read_text(encoding="utf-8")):
        if m["name"]:
            files[m["name"]] = m["body"]
        else:
            steps.append((m["kind"], m["body"].strip()))
    return files, steps


def _run_step(kind: str, text: str, capsys) -> str:
    """One documented step in the working directory; returns what it printed."""
    from vbi_backends.cli import main

    capsys.readouterr()
    if kind == "python":
        exec(compile(text, str(DOC), "exec"), {"__name__": "__doc_example__"})
    else:
        argv = shlex.split(text)
        if argv[0] == "python":
            runpy.run_path(argv[1], run_name="__main__")
        else:
            assert argv[0] == "vbi"
            assert main(argv[1:]) == 0, capsys.readouterr().err
    return capsys.readouterr().out


def _write(tmp_path: Path, names: list[str]) -> None:
    files, _ = _doc_steps()
    for n in names:
        (tmp_path / n).write_text(files[n])


def _check_girder_moments(summary: dict, forces_file: Path) -> None:
    """The forces file against beam theory: the two midspan girder moments add up to
    the girders' share of the deck's flexural stiffness times P L / 4."""
    from vbi_backends.result import Result

    z = np.load(forces_file)
    assert sorted(z["element_tags"]) == [1006, 1106]
    f = z["element_force@1006"]
    assert f.shape == (z["t"].size, 12) and str(z["element_response@1006"]) == "localForce"
    # max_element_moment is the largest |My|, |Mz| at either end
    assert summary["max_element_moment"]["1006"] == pytest.approx(
        np.max(np.abs(f[:, [4, 5, 10, 11]])), rel=1e-12)
    res = Result.from_npz(forces_file.parent / "result.npz")
    p, span = float(res.static_wheel_load.sum()), 12.0
    ei_g, ei_s = 2 * 3.0e10 * 2.5e-2, 3.0e10 * 4.0 * 0.25**3 / 12
    static = ei_g / (ei_g + ei_s) * p * span / 4
    m = np.max(np.abs(z["element_force@1006"][:, 10] + z["element_force@1106"][:, 10]))
    # the dynamic peak is at most the run's DAF above the static share (plus 3 % for
    # the plate's transverse action, Poisson coupling nu^2 = 4 %), and the quasi-static
    # peak within 5 % below it (measured ratio 0.998 with DAF 1.057)
    assert 0.95 * static < m < (res.daf() + 0.03) * static
    # reactions: the vertical DOFs of the end lines carry the load (order P)
    assert 0.9 * p < _vertical_reactions(z, 3) < 1.2 * p


def _vertical_reactions(z, dof: int) -> float:
    """Peak over time of the summed support reactions at DOF ``dof`` (1-based), N."""
    return float(np.max(z["reactions"][:, z["reaction_dofs"][:, 1] == dof].sum(axis=1)))


def test_documented_opensees_crossing(tmp_path, monkeypatch, capsys):
    # the page's vbi run step exactly (the whole page: the slow test below)
    pytest.importorskip("openseespy.opensees")
    monkeypatch.chdir(tmp_path)
    _write(tmp_path, ["deck.py", "deck.toml"])
    _, steps = _doc_steps()
    out = _run_step(*steps[0], capsys)
    _check_girder_moments(json.loads(out), tmp_path / "forces.npz")


def _check_study(folder: Path) -> None:
    rows = (folder / "metrics.csv").read_text().splitlines()
    head = rows[0].split(",")
    assert "element_moment@1006" in head and len(rows) == 5          # 2 samples x 2
    col, be = head.index("element_moment@1006"), head.index("backend")
    by = {}
    for r in rows[1:]:
        by.setdefault(r.split(",")[be], []).append(float(r.split(",")[col]))
    # modal (default modes + static correction) vs coupled-fem: docs/fem.md's 2 %
    # accuracy of recovered section forces (measured 0.02 %)
    np.testing.assert_allclose(by["modal"], by["coupled-fem"], rtol=0.02)


@pytest.mark.slow
def test_documented_example_end_to_end(tmp_path, monkeypatch, capsys):
    # every step of docs/own_bridge.md in order, in one folder
    pytest.importorskip("openseespy.opensees")
    pytest.importorskip("xarray")
    pytest.importorskip("zarr")
    pytest.importorskip("ospgrillage")
    monkeypatch.chdir(tmp_path)
    files, steps = _doc_steps()
    _write(tmp_path, list(files))
    outs = [_run_step(k, t, capsys) for k, t in steps]
    _check_girder_moments(json.loads(outs[0]), tmp_path / "forces.npz")
    _check_study(tmp_path / "results")
    import xarray as xr

    h = xr.open_zarr(tmp_path / "results" / "histories.zarr")
    my = h["element_force@1006"]
    assert my.dims[-2:] == ("step", "component_12") and my.sizes["sample"] == 2
    printed = outs[2].split()                       # the python step's two prints
    assert len(printed) >= 2 and float(printed[-1]) > 0
    g = json.loads(outs[4])
    assert len(g["max_element_moment"]) == 214
    from vbi_backends.result import Result

    z = np.load(tmp_path / "grillage_forces.npz")
    p = float(Result.from_npz(tmp_path / "grillage.npz").static_wheel_load.sum())
    # the grillage's supports carry the truck (vertical = y, DOF 2, in ospgrillage axes):
    # with the whole truck on the 16 m deck the reactions are its weight (+- dynamics)
    assert 0.9 * p < _vertical_reactions(z, 2) < 1.3 * p


def test_section_force_refusals(tmp_path, monkeypatch, capsys):
    pytest.importorskip("openseespy.opensees")
    from vbi_backends.cli import main

    monkeypatch.chdir(tmp_path)
    _write(tmp_path, ["deck.py", "deck.toml"])
    for argv, msg in [
        (["--forces", "f.npz", "--backend", "planar"], "--forces needs backend"),
        (["--forces", "f.npz", "--elements", "1006,77"], "element 77 has no recorded"),
        (["--forces", "f.npz", "--elements", "a,b"], "--elements must be"),
        (["--elements", "1006"], "go with --forces"),
        (["--forces", "f.csv"], "unknown file type"),
    ]:
        assert main(["run", "deck.toml", "-o", "r.npz", *argv]) == 2
        err = capsys.readouterr().err
        assert msg in err and len(err.strip().splitlines()) == 1, err
        assert not (tmp_path / "r.npz").exists() and not (tmp_path / "f.npz").exists()


def test_study_elements_refusals():
    from vbi_backends.study import Study, StudyError

    base = {"study": {"name": "t", "seed": 1, "samples": 1},
            "grid": {"speeds": [10.0], "descriptions": ["identical"],
                     "backends": ["coupled-fem"]},
            "road": {"class": "A"}, "vehicle": {"type": "quarter_car"},
            "bridge": {"type": "opensees", "script": "deck.py", "deck_z": 0.0}}
    out = {"quantities": ["element_moment"], "elements": [1006]}
    for changes, msg in [
        ({"outputs": out}, "store_dofs = true"),
        ({"outputs": out, "bridge": {"type": "beam"}}, "needs an imported bridge"),
        ({"outputs": {"quantities": ["element_moment"]}}, "go together"),
        ({"outputs": {"quantities": ["dlc"], "elements": [1.5]}}, "element tags"),
        ({"outputs": out, "grid": {**base["grid"], "backends": ["planar"]}},
         "'coupled-fem' or 'modal'"),
    ]:
        with pytest.raises(StudyError, match=msg):
            Study.from_dict({**base, **changes}, check_backends=False)
    st = Study.from_dict({**base, "outputs": out, "grid": {**base["grid"],
                                                           "backends": ["modal"]}},
                         check_backends=False)
    assert st.metric_names == ("element_moment@1006",) and st.elements == (1006,)
    assert st.to_dict()["outputs"]["elements"] == [1006]
    # a study without elements keeps its old definition (and fingerprint)
    plain = Study.from_dict({**base, "outputs": {"quantities": ["dlc"]}}, check_backends=False)
    assert "elements" not in plain.to_dict()["outputs"]


GIRDER_RUN = """
backend = "coupled-fem"
[bridge]
type = "girder_bridge"
mesh = [20, 8]
damping = 0.02
[vehicle]
type = "moving_force"
P = 1.0e5
speed = 10.0
lane_offset = 1.2
"""


def test_vbi_run_forces_on_a_girder_deck(tmp_path, capsys):
    # a built-in girder deck: --forces writes each girder's moment at midspan; statics
    # of the simply supported span give the total P L / 4 with the force at midspan
    from vbi_backends.cli import main

    (tmp_path / "g.toml").write_text(GIRDER_RUN)
    out = tmp_path / "forces.npz"
    assert main(["run", str(tmp_path / "g.toml"), "-o", str(tmp_path / "r.npz"),
                 "--forces", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out)
    z = np.load(out)
    assert float(z["section_x"]) == pytest.approx(12.5)
    gm = z["girder_moment"]
    assert gm.shape == (z["t"].size, 4) and z["girder_y"].size == 4
    assert summary["max_girder_moment"] == pytest.approx(list(gm.max(axis=0)), rel=1e-12)
    # the girder strips add up to the section moment; its peak is P L / 4 within the
    # run's moment DAF (above) and the moment recovery's mesh error (a few %, below:
    # column-centre interpolation on 20 elements per span)
    from vbi_backends.result import Result

    res = Result.from_npz(tmp_path / "r.npz")
    total = gm.sum(axis=1).max()
    ref = 1.0e5 * 25.0 / 4
    assert 0.95 * ref < total < (res.daf("moment") + 0.02) * ref
    # the girder under the eccentric force (y = +1.2 m: girders at -3.6, -1.2, 1.2, 3.6)
    # carries the largest share
    assert int(np.argmax(gm.max(axis=0))) == int(np.argmin(np.abs(z["girder_y"] - 1.2)))


def test_study_unknown_element_is_refused_before_the_run(tmp_path):
    # the tags are checked against the built bridge in the parent, before anything runs
    pytest.importorskip("openseespy.opensees")
    from vbi_backends.study import Study, StudyError
    from vbi_backends.study.simulation import check_models

    _write(tmp_path, ["deck.py"])
    st = Study.from_dict({
        "study": {"name": "t", "seed": 1, "samples": 1},
        "grid": {"speeds": [10.0], "descriptions": ["identical"], "backends": ["modal"]},
        "road": {"class": "A"}, "vehicle": {"type": "quarter_car"},
        "bridge": {"type": "opensees", "script": "deck.py", "deck_z": 0.0},
        "outputs": {"quantities": ["element_moment"], "elements": [1006, 77]}},
        base_dir=tmp_path)
    with pytest.raises(StudyError, match="element 77 has no recorded force"):
        check_models(st)
