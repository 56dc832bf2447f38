"""Study metrics: every one on the deck (its stated extent), roll and pitch RMS.

The on-deck windows are recomputed here from the wheel positions and the deck's extent
in road coordinates (``approach <= x <= approach + L``), not from ``Result.on_deck``, and
the per-tyre forces of the pitch-plane model from its symmetric tyre split (each of an
axle's two tyres carries half the axle force), so the checks are independent of the
implementation.
"""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np
import pytest

from vbi_backends.result import wk_filter
from vbi_backends.study import Study, simulate_task
from vbi_backends.study.simulation import metric_value

APPROACH, SPAN = 10.0, 20.0
BASE = {
    "study": {"name": "metrics", "seed": 7, "samples": 1},
    "grid": {"speeds": [20.0], "descriptions": ["independent"], "backends": ["planar"]},
    "road": {"class": "A", "dx": 0.1, "approach": APPROACH},
    "bridge": {"type": "beam", "spans": [SPAN], "EI": 3.0e10, "mass_per_length": 15000.0,
               "n_elements": 10, "damping": 0.02},
    "vehicle": {"type": "h20_44", "lane_offset": 0.0},
    # an 8 cm plank on the rigid approach: the peak force and the lift-offs are there
    "bumps": [{"x": 5.0, "height": 0.08, "length": 0.6}],
    "outputs": {"quantities": ["max_contact_force", "liftoff_count", "dlc", "body_acc_rms",
                               "body_roll_acc_rms", "body_pitch_acc_rms"]},
}


def study(**changes) -> Study:
    d = copy.deepcopy(BASE)
    d.update(changes)
    return Study.from_dict(d)


def _result(st: Study, backend: str):
    from vbi_backends.study.plan import study_bridge
    from vbi_backends.study.simulation import _simulate, road_for

    task = next(t for t in st.tasks() if t.backend == backend)
    return task, _simulate(st, task, road_for(st, task, study_bridge(st)))


def _on_deck(res) -> np.ndarray:
    """(nt, n_wheels): the wheel's road coordinate within the deck's extent."""
    x = res.wheel_x
    return (x >= APPROACH - 1e-9) & (x <= APPROACH + SPAN + 1e-9)


def _events(off: np.ndarray) -> int:
    """Number of maximal runs of True in a boolean vector."""
    return int(np.sum(np.diff(np.concatenate([[0], off.astype(int), [0]])) == 1))


def test_contact_metrics_ignore_a_peak_and_liftoffs_on_the_approach():
    st = study()
    task, res = _result(st, "planar")
    got = simulate_task(st, task)
    deck = _on_deck(res)
    assert res.wheel_x.shape[1] == 2                   # two lumped axles, two tyres each
    tyre = 0.5 * res.contact_force                     # the symmetric split of an axle
    on_deck_peak = float(np.max(tyre[deck]))
    whole_run_peak = float(np.max(tyre))
    assert whole_run_peak > 1.3 * on_deck_peak          # the plank's peak is on the approach
    assert got["max_contact_force"] == pytest.approx(on_deck_peak, rel=1e-12)
    # lift-offs: the plank lifts the axles on the approach, none on the (class A) deck
    whole = sum(_events(~res.in_contact[:, w]) for w in range(2))
    on = sum(_events(~res.in_contact[:, w] & deck[:, w]) for w in range(2))
    assert whole >= 1
    assert got["liftoff_count"] == 2 * on               # per tyre: 2 tyres per axle
    assert got["liftoff_count"] < 2 * whole
    # dlc: per wheel over its own on-deck samples (the plank's transient is excluded)
    dlc = [np.std(res.contact_force[deck[:, w], w]) / np.mean(res.contact_force[deck[:, w], w])
           for w in range(2)]
    assert got["dlc"] == pytest.approx(max(dlc), rel=1e-12)
    # the body metrics' window: while any wheel is on the deck (Wk filtered from rest
    # over the whole record, then the window)
    on = np.any(deck, axis=1)
    bounce = res.vehicle_acceleration[:, res.vehicle_dofs.index("0:body.bounce")]
    assert got["body_acc_rms"] == pytest.approx(float(np.sqrt(np.mean(bounce[on]**2))),
                                                rel=1e-12)
    wk = wk_filter(bounce, res.dt)[on]
    assert metric_value(res, "body_acc_rms_wk") == pytest.approx(
        float(np.sqrt(np.mean(wk**2))), rel=1e-12)
    assert got["body_acc_rms"] < res.body_acceleration_rms(window="all")   # the plank


def test_liftoff_on_the_deck_counts_an_event_from_the_deck_entry():
    """A wheel airborne across the deck entry counts once, from the entry (the window is
    the deck samples of that wheel); an event wholly on the approach does not count."""
    st = study(bumps=[], road={"class": "A", "dx": 0.1, "approach": APPROACH})
    _, res = _result(st, "planar")
    deck = _on_deck(res)
    k0 = int(np.argmax(deck[:, 0]))                    # first on-deck sample of axle 0
    contact = np.ones_like(res.in_contact)
    contact[k0 - 5:k0 + 5, 0] = False                  # airborne across the deck entry
    contact[2:6, 1] = False                            # airborne on the approach only
    r = dataclasses.replace(res, in_contact=contact)
    assert r.liftoff().count.tolist() == [1, 1]
    assert r.liftoff(window="deck").count.tolist() == [1, 0]
    assert r.liftoff(window="deck").duration[0] == pytest.approx(5 * r.dt)
    assert metric_value(r, "liftoff_count") == 2.0     # axle 0's two tyres
    with pytest.raises(ValueError, match="window must be 'deck' or 'all'"):
        r.liftoff(window="approach")


def test_roll_and_pitch_rms_against_an_independent_recomputation():
    """3D truck on modal: roll and pitch RMS on the deck equal the RMS of the named DOF's
    acceleration over the samples where a wheel is on the deck; a pure sine written into
    the roll column gives amplitude / sqrt(2) (the window holds ~50 periods, so the
    discrete RMS differs from it by < 1 / (2 pi * 50) relative)."""
    st = study(bumps=[], grid={"speeds": [20.0], "descriptions": ["independent", "identical"],
                               "backends": ["modal", "planar", "vertical"]})
    out = {t.backend: simulate_task(st, t) for t in st.tasks()
           if t.description == "independent"}
    # one profile under both wheel lines: the 3D truck is its pitch-plane model (no roll;
    # pitch equal to the planar one within modal truncation, ~1e-3 as for the forces)
    same = {t.backend: simulate_task(st, t) for t in st.tasks()
            if t.description == "identical" and t.backend != "vertical"}
    assert same["modal"]["body_roll_acc_rms"] < 1e-9 * same["modal"]["body_pitch_acc_rms"]
    assert same["modal"]["body_pitch_acc_rms"] == pytest.approx(
        same["planar"]["body_pitch_acc_rms"], rel=5e-3)
    _, res = _result(st, "modal")
    sel = np.any(_on_deck(res), axis=1)
    for dof, name in (("roll", "body_roll_acc_rms"), ("pitch", "body_pitch_acc_rms")):
        a = res.vehicle_acceleration[sel, res.vehicle_dofs.index(f"0:body.{dof}")]
        assert out["modal"][name] == pytest.approx(float(np.sqrt(np.mean(a**2))), rel=1e-12)
        assert out["modal"][name] > 0
    # the planar model has pitch, no roll; the vertical one neither
    assert out["planar"]["body_pitch_acc_rms"] > 0
    assert math.isnan(out["planar"]["body_roll_acc_rms"])
    assert math.isnan(out["vertical"]["body_pitch_acc_rms"])
    assert math.isnan(out["vertical"]["body_roll_acc_rms"])
    # closed form: a sine of ~50 periods over the deck window
    t_deck = res.t[sel][-1] - res.t[sel][0]
    f, amp = 50.0 / t_deck, 0.3
    acc = res.vehicle_acceleration.copy()
    acc[:, res.vehicle_dofs.index("0:body.roll")] = amp * np.sin(2 * np.pi * f * res.t)
    r = dataclasses.replace(res, vehicle_acceleration=acc)
    assert metric_value(r, "body_roll_acc_rms") == pytest.approx(amp / math.sqrt(2),
                                                                 rel=1 / (2 * np.pi * 50))


def test_rotation_metrics_refuse_weighting_and_bad_dofs():
    _, res = _result(study(bumps=[]), "planar")
    with pytest.raises(ValueError, match="dof must be one of"):
        res.body_acceleration_rms(dof="yaw")
    with pytest.raises(ValueError, match="weighted=True applies to dof='bounce'"):
        res.body_acceleration_rms(weighted=True, dof="pitch")
    with pytest.raises(ValueError, match="quantity must be a point-independent metric"):
        metric_value(res, "daf_deflection")


def test_rotation_metrics_are_accepted_by_name_and_not_by_default():
    assert "body_roll_acc_rms" in study().metric_names
    d = copy.deepcopy(BASE)
    del d["outputs"]
    names = Study.from_dict(d).metric_names
    assert "body_roll_acc_rms" not in names and "max_contact_force" in names


def test_liftoff_table_reports_per_tyre_on_reduced_backends(tmp_path, monkeypatch):
    """The validation's lift-off table (paper_study.liftoff_demo) on planar / vertical:
    the force column is the TYRE force (half the lumped axle force of the symmetric
    H20-44, recomputed here), the event columns are per tyre (4 tyres, not 2 axles)."""
    pytest.importorskip("matplotlib")
    import vbi_backends as vbi
    from validation import paper_study as P

    beam = vbi.bridges.beam(spans=[SPAN], EI=3.0e10, mass_per_length=15000.0,
                            n_elements=10, damping=0.02)
    monkeypatch.setattr(P, "_preset", lambda name: beam)
    monkeypatch.setattr(P, "BACKENDS", ("planar", "vertical"))
    out = P.liftoff_demo(tmp_path)
    rows = [line.split("|")[1:-1] for line in out["table"].splitlines()[2:]]
    assert [r[0].strip() for r in rows] == ["planar", "vertical"]
    bump = vbi.Bump(x=30.0 + SPAN / 2, height=0.04, length=1.0, shape="rectangular")
    for r in rows:
        res = vbi.simulate(vbi.Scenario(bridge=beam, vehicle=vbi.vehicles.h20_44(),
                                        speed=20.0, approach=30.0, bumps=[bump],
                                        tyre_patch="vehicle"),   # the demo's tyre model
                           backend=r[0].strip())
        assert float(r[4]) == pytest.approx(0.5 * np.max(res.contact_force) / 1e3, abs=0.05)
        assert len(r[1].split(",")) == 4           # events per tyre: 2 axles x 2 tyres
