"""The validation scripts run: a tiny subset of `validation/run_all.py`, in-process (< 60 s)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

H = pytest.importorskip("validation._harness")


def test_not_run_is_reported_never_faked(tmp_path):
    """A case whose dependency is missing is 'not run' with the reason; a crash is 'error'."""

    def missing(ctx):
        H.require("roadsurf.no_such_module_xyz")

    def crashes(ctx):
        raise RuntimeError("boom")

    ctx = H.Context(quick=True, figures=tmp_path)
    c1 = H.Case("x", "g", "t", "c", "r", missing)
    c2 = H.Case("y", "g", "t", "c", "r", crashes)
    r1, r2 = H.run_case(c1, ctx), H.run_case(c2, ctx)
    assert r1.status == "not run" and "no_such_module_xyz" in r1.reason
    assert r2.status == "error" and "boom" in r2.reason


def test_outcome_verdict_follows_error_and_tolerance(tmp_path):
    ctx = H.Context(quick=True, figures=tmp_path)
    ok = H.Case("a", "g", "t", "c", "r", lambda c: H.Outcome(0.5, 1.0, "e", "s"))
    bad = H.Case("b", "g", "t", "c", "r", lambda c: H.Outcome(2.0, 1.0, "e", "s"))
    nan = H.Case("n", "g", "t", "c", "r", lambda c: H.Outcome(float("nan"), 1.0, "e", "s"))
    assert H.run_case(ok, ctx).status == "pass"
    assert H.run_case(bad, ctx).status == "fail"
    assert H.run_case(nan, ctx).status == "fail"  # a NaN error never passes


def test_run_all_subset_writes_report(tmp_path):
    """run_all on fast cases (ISO classification, coherence fits, Fryba, plate) passes them
    and writes REPORT.md with the summary and one figure per case."""
    from validation import run_all

    ids = ["iso8608-classify", "coherence-fits", "moving-force-fryba"]
    assert run_all.main(["--quick", "--out", str(tmp_path), "--cases", *ids, "--no-study",
                         "--no-performance"]) == 0
    text = (tmp_path / "REPORT.md").read_text()
    assert "## Summary" in text and "Total runtime" in text
    for cid in ids:
        line = next(ln for ln in text.splitlines() if ln.startswith(f"| [{cid}]"))
        assert "PASS" in line, line
    assert len(list((tmp_path / "figures").glob("*.png"))) == len(ids)


def test_modal_reference_matches_fryba():
    """The independent reference itself: a light mass on a very stiff spring is nearly a
    moving force (its weight), so the modal solution must reproduce Fryba's series."""
    import numpy as np

    from validation._reference import BeamData, fryba_moving_force, modal_reference

    bm = BeamData(25.0, 4.865e10, 18358.0)
    v, P = 20.0, 1.0e4
    m = P / 9.81  # the mass's weight is the force (1.02 t)
    ref = modal_reference(bm, [m], [], [], 1.0e10, 0.0, v, bm.L / v, n_modes=20,
                          max_step=1e-4, rtol=1e-9)
    t = np.linspace(0.0, bm.L / v, 200)
    u = ref.deflection(t, bm.L / 2)
    uf = fryba_moving_force(bm, P, v, bm.L / 2, t, n_modes=20)
    # the mass (on a 1e10 N/m spring: 500 Hz, far above the bridge) follows the deck, so
    # its inertia adds a relative effect ~ m / (m_beam L) = 1.02e3 / 4.6e5 ~ 2e-3
    assert np.max(np.abs(u - uf)) / np.max(np.abs(uf)) < 5e-3


def test_paper_study_slow_trucks_run_in_for_their_own_settling_time():
    # The paper study's road is generated for the top speed's run-in; a slower truck starts
    # further along it so that it runs in for the same settling time (exact arithmetic).
    import vbi_backends as vbi
    from validation.paper_study import run_in_start
    from vbi_backends.motion import RUN_IN_TOLERANCE, run_in_approach

    veh = vbi.vehicles.h20_44()
    approach = run_in_approach([vbi.VehiclePass(veh, 35.0, 0.0)])
    ts = veh.settling_time(RUN_IN_TOLERANCE)
    for v in (10.0, 22.5, 35.0):
        start = run_in_start(veh, v, 0.0, approach)
        assert (approach - start - veh.length) / v == pytest.approx(ts, rel=1e-12)
    assert run_in_start(veh, 50.0, 0.0, approach) == 0.0   # never before the road


@pytest.mark.parametrize("backend", ["coupled-fem", "planar", "vertical"])
def test_paper_cell_equals_paper_task_one_at_a_time(backend):
    # the paper study's batch path (one cell, crossings advanced together; on the 1D
    # backends one equivalent beam for the cell) against single crossings: equal to
    # round-off (1e-10 relative: the same sums in another order)
    from validation.paper_study import paper_cell, paper_task, study_dict
    from vbi_backends.study import Study

    st = Study.from_dict(study_dict("continuous_slab", "C", 2, [25.0]))
    tasks = [t for t in st.tasks() if t.backend == backend
             and t.description in ("identical", "surface")]
    assert len(tasks) == 4
    batch = paper_cell(st, tasks)
    for t, m in zip(tasks, batch):
        one = paper_task(st, t)
        assert one.keys() == m.keys()
        for k in one:
            assert m[k] == pytest.approx(one[k], rel=1e-10, nan_ok=True), (t.key, k)


def test_paper_study_tables_do_not_depend_on_the_factorisation():
    # Issue 16, goal 4: the study's girder deck (4,168 DOF) now runs on PARDISO ("auto"
    # with the extra); a sub-grid of the study on the banded factor (the path of the
    # committed report) gives the same metrics up to rounding: 1e-9 relative (the
    # factorisations round differently, measured ~1e-11 on the DAF)
    pytest.importorskip("pypardiso")
    import copy

    from validation.paper_study import paper_cell, study_dict
    from vbi_backends.study import Study

    d = study_dict("girder_bridge", "C", 2, [10.0, 15.0, 20.0, 25.0, 30.0, 35.0])
    d["grid"].update(speeds=[30.0], backends=["coupled-fem"])
    got = {}
    for solver in ("band", "auto"):
        ds = copy.deepcopy(d)
        ds["backend_options"] = {"coupled-fem": {"solver": solver}}
        st = Study.from_dict(ds)
        tasks = [t for t in st.tasks() if t.description in ("independent", "surface")]
        got[solver] = paper_cell(st, tasks)
    assert len(got["band"]) == 4
    for a, b in zip(got["auto"], got["band"]):
        for k in b:
            assert a[k] == pytest.approx(b[k], rel=1e-9, abs=1e-12, nan_ok=True), k


def test_paper_study_toml_is_the_study_definition(tmp_path):
    # the study.toml written next to the results (for `vbi study <file>`) is the same
    # definition, backend sub-tables included (store_dofs = false: the metrics read the
    # recorded points)
    import tomllib

    from validation.paper_study import study_dict, study_toml
    from vbi_backends.study import Study, load_study

    d = study_dict("girder_bridge", "A", 2, [10.0, 35.0])
    text = study_toml(d)
    assert '[backend_options."coupled-fem"]' in text
    assert tomllib.loads(text) == d
    path = tmp_path / "study.toml"
    path.write_text(text)
    st = load_study(path)
    assert st.fingerprint == Study.from_dict(d).fingerprint
    assert st.backend_options["planar"] == {"store_dofs": False}
