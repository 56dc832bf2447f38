"""The study report: code dynamic allowances next to the simulated DAF distribution."""

from __future__ import annotations

import copy
import json
import multiprocessing
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from vbi_backends.study import Study, read_metrics, run_study

ROOT = Path(__file__).resolve().parents[1]

SYNTH = {
    "study": {"name": "synthetic", "seed": 7, "samples": 5},
    "grid": {"speeds": [10.0, 30.0], "descriptions": ["identical", "isotropic"],
             "backends": ["planar"]},
    "road": {"class": "C"},
    "bridge": {"type": "beam", "spans": [25.0]},
    "vehicle": {"type": "h20_44"},
    "outputs": {"quantities": ["daf_deflection", "dlc"], "points": ["midspan", 3.0]},
    "task": {"function": "vbi_backends.study.tasks:synthetic_task"},
}


def _section(report: str, title: str) -> list[str]:
    lines = report.splitlines()
    i = lines.index(title)
    out = []
    for ln in lines[i + 1:]:
        if ln.startswith("#"):
            break
        out.append(ln)
    return out


def _table(lines: list[str]) -> list[list[str]]:
    rows = [ln.strip("|").split("|") for ln in lines if ln.startswith("|")]
    return [[c.strip() for c in r] for r in rows[2:]]       # header and rule dropped


def test_report_prints_the_code_allowances_and_the_share_above_them(tmp_path):
    st = Study.from_dict(copy.deepcopy(SYNTH))
    run_study(st, tmp_path / "o", workers=1, progress=False, figures=False)
    report = (tmp_path / "o" / "report.md").read_text()
    assert "span L = 25 m" in report
    factors = dict(_table(_section(report, "## Code dynamic allowances")))
    # hand values: LRFD IM 33/15/75 %, AASHTO Std 1 + 50/(L_ft + 125), phi_fat 1.2/1.4
    by_hand = [1.33, 1.15, 1.75, 1 + 50 / (25 / 0.3048 + 125), 1.2, 1.4]
    assert [float(v) for v in factors.values()] == pytest.approx(by_hand, abs=5e-5)
    m = read_metrics(tmp_path / "o")
    for name, dist in (("daf_deflection", 12.5), ("daf_deflection@3m", 3.0)):
        sec = _section(report, f"### {name} against the code allowances")
        # dphi_fat = 1.3 (1 - D/26) >= 1 at the section's distance from the deck end
        dphi = max(1.0, 1.3 * (1 - dist / 26))
        header = next(ln for ln in sec if ln.startswith("| speed"))
        # every share column names its code factor and value (no bare "> 1.0000")
        assert header.rstrip(" |").endswith(f"share > EN 1991-2 4.6.1(6) dphi_fat, "
                                            f"D = {dist:g} m ({dphi:.4f})")
        assert header.count("share > ") == 7
        rows = _table(sec)
        assert len(rows) == 4                               # 2 speeds x 2 descriptions
        for r in rows:
            sel = (m["speed"] == float(r[0])) & (m["description"] == r[1])
            x = m[name][sel]
            assert int(r[3]) == x.size == 5
            assert float(r[4]) == pytest.approx(x.mean(), rel=1e-3)
            assert float(r[6]) == pytest.approx(x.max(), rel=1e-3)
            shares = [f"{np.mean(x > f):.0%}" for f in [*by_hand, dphi]]
            assert r[7:] == shares


def test_no_daf_quantity_no_code_section(tmp_path):
    d = copy.deepcopy(SYNTH)
    d["outputs"] = {"quantities": ["dlc"]}
    run_study(Study.from_dict(d), tmp_path / "o", workers=1, progress=False, figures=False)
    assert "Code dynamic allowances" not in (tmp_path / "o" / "report.md").read_text()


def test_report_titles_carry_units_verdicts_and_the_tyre_dimension(tmp_path):
    from vbi_backends.study.figures import figure_cell
    from vbi_backends.study.report import metric_title

    d = copy.deepcopy(SYNTH)
    d["grid"]["tyres"] = ["point", [0.254, 0.508]]
    d["outputs"] = {"quantities": ["daf_deflection", "max_contact_force"]}
    st = Study.from_dict(d)
    run_study(st, tmp_path / "o", workers=1, progress=False, figures=False)
    report = (tmp_path / "o" / "report.md").read_text()
    assert "- tyre models: point, 0.254x0.508 (reference: `point`" in report
    sec = _section(report, "## daf_deflection (-, dimensionless)")
    assert "## max_contact_force (N)" in report.splitlines()
    header = next(ln for ln in sec if ln.startswith("| speed"))
    cols = [c.strip() for c in header.strip("|").split("|")]
    assert cols[3] == "tyre"
    assert cols.count("verdict (band)") == 3          # description, backend, tyre
    assert cols[-3:] == ["- tyre point", "CI", "verdict (band)"]
    rows = _table(sec)
    assert len(rows) == 2 * 2 * 2                     # speeds x descriptions x tyres
    for r in rows:
        if r[3] == "point":
            assert r[-1] == ""                        # the reference tyre: no difference
        else:
            verdict, band = r[-1].rsplit(" (", 1)
            assert verdict in ("different", "equivalent", "within error band",
                               "inconclusive")
            assert band == "+-0.002)"                 # the DAF band
    assert metric_title("body_acc_rms") == "body_acc_rms (m/s^2)"
    assert metric_title("daf_moment@3m") == "daf_moment@3m (-, dimensionless)"
    assert figure_cell(st) == "tyre point"
    vt = Study.from_dict({**copy.deepcopy(SYNTH), "grid": {**SYNTH["grid"],
                                                          "lane_offsets": [0.0, 1.0]}})
    assert figure_cell(vt) == "vehicle of the study, lane 0 m"


def _fake_paper_rows(effects, samples=12, speeds=(10.0, 35.0), seed=0):
    """Paper-study rows (coupled-fem) with fixed description / tyre effects added to a
    shared per-sample scatter (the paired road) and a small independent noise."""
    from validation.paper_study import DESCRIPTIONS, TYRE

    rng = np.random.default_rng(seed)
    rows = []
    for i in range(samples):
        base = rng.normal(0.0, 1.0, 3)
        for s in speeds:
            for d in DESCRIPTIONS:
                for t in ("point", TYRE):
                    e = effects.get((d, t), 0.0)
                    m = {"daf_deflection": 1.1 + 0.05 * base[0] + e + 1e-4 * rng.normal(),
                         "daf_moment": 1.08 + 0.04 * base[0] + e + 1e-4 * rng.normal(),
                         "body_acc_rms": 0.5 + 0.05 * base[1] + 1e-4 * rng.normal(),
                         "body_roll_acc_rms": 0.3 + 0.03 * base[2] + 1e-4 * rng.normal()}
                    rows.append({"sample": i, "speed": s, "description": d, "tyre": t,
                                 "backend": "coupled-fem", "metrics": m, "status": "ok"})
    return rows


def test_conclusions_name_the_tyre_and_call_effects_only_beyond_chance_and_error():
    from validation import report as R
    from validation.paper_study import CRUDE_FIT, TYRE

    # a DAF effect of 0.02 (10x the band), and one of 0.0012 that the paired intervals
    # resolve (noise 1e-4 per sample) but that lies inside the +-0.002 error band
    effects = {("identical", TYRE): 0.02, (f"fit:{CRUDE_FIT}", TYRE): 0.0012}
    st = {"speeds": [10.0, 35.0], "samples": 12,
          "results": {("girder_bridge", "C"): _fake_paper_rows(effects)}}
    text = R.study_conclusions(st)
    lines = {ln.split(" [")[0]: ln for ln in text.splitlines() if ln.startswith("* ")}
    big = lines["* identical vs surface, daf_deflection"]
    assert "[both sides tyre `vehicle`]" in big and "**effect measured" in big
    assert "(band +-0.002)" in big
    small = lines[f"* fit:{CRUDE_FIT} vs isotropic, daf_deflection"]
    assert "2 of 2 intervals exclude zero" in small and "0 of 2 lie outside" in small
    assert "effect measured" not in small and "**equivalent" in small
    none = lines["* independent vs surface, daf_deflection"]
    assert "effect measured" not in none
    tyre = lines["* identical, daf_deflection"]
    assert "[tyre `vehicle` - tyre `point`, same road and description]" in tyre
    assert "**effect measured" in tyre
    assert "isotropic` and `surface` are the same lines by construction" in text


_FIGURES_CHILD = """
import json, sys
from vbi_backends.study import Study, run_study
from vbi_backends.study.figures import FIGURES, _processes, render_figures
from vbi_backends.study.identity import code_identity, task_identity
from vbi_backends.study.store import StudyStore
from vbi_backends.study.summary import summarize, with_task_fields
from vbi_backends.study.tasks import synthetic_task

st = Study.from_dict(json.loads(sys.argv[1]))
run_study(st, sys.argv[2], workers=1, progress=False, figures=False)
store = StudyStore(sys.argv[2], st, task_identity(synthetic_task),
                   code=code_identity(synthetic_task))
rows = with_task_fields(st, store.rows(st.tasks()))
store.close()
head, body = summarize(st, rows)
summary = [dict(zip(head, r)) for r in body]
assert _processes(len(FIGURES), 3) == 3            # three forked processes draw
here = render_figures(st, rows, summary, processes=1)
forked = render_figures(st, rows, summary, processes=3)
assert [k for k, _, _ in here] == [k for k, _, _ in FIGURES]   # all six apply here
assert all(png[:8] == b"\\x89PNG\\r\\n\\x1a\\n" for _, _, png in here)
print("same" if forked == here else "different")
"""


@pytest.mark.skipif("fork" not in multiprocessing.get_all_start_methods(),
                    reason="figures are drawn on forked processes only where fork exists")
def test_figures_drawn_on_processes_equal_those_drawn_here(tmp_path):
    # render_figures forks one process per figure (up to the cores) from a process with
    # one thread (a fresh interpreter here: the test process may run threads); what they
    # return is what one process draws: the same PNG bytes, figures, FIGURES order
    d = copy.deepcopy(SYNTH)
    d["grid"]["backends"] = ["planar", "vertical"]
    d["outputs"]["quantities"] = ["daf_deflection", "body_acc_rms"]
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    res = subprocess.run([sys.executable, "-c", _FIGURES_CHILD, json.dumps(d),
                          str(tmp_path / "o")], env=env, capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split()[-1] == "same"
