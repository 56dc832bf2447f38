"""Drive-by signals, sensors, identification and scores (vbi_backends.driveby)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

import roadsurf as rs
import vbi_backends as vbi
from vbi_backends import driveby as db
from vbi_backends.driveby import identify, sensors
from vbi_backends.driveby.signals import integrate

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

SEED = 20261222


@pytest.fixture(scope="module")
def beam():
    return vbi.bridges.beam(n_elements=20)


def _deck_under_wheel(br, res, sc, road):
    """Road elevation + deck displacement under wheel 0 (independent of the Result's
    contact-point formula: from the road samples and the bridge DOF history)."""
    xw = res.wheel_x[:, 0]
    rz = np.interp(xw, road.x, road.z[0])
    rows = br.deck_interpolation(xw - sc.approach)
    w = np.asarray(rows.multiply(res.dof_history).sum(axis=1)).ravel()
    return rz + w


@pytest.mark.parametrize("ct", [0.0, 300.0])
def test_contact_point_is_road_plus_deck(beam, ct):
    road = rs.tracks(rs.ISO8608("B"), offsets=[0.0], length=80.0, dx=0.05,
                     coherence="identical", seed=SEED)
    veh = vbi.vehicles.quarter_car(ct=ct)
    sc = vbi.Scenario(bridge=beam, vehicle=veh, speed=10.0, road=road)
    res = vbi.simulate(sc, backend="coupled-fem", store_dofs=True)
    cp = res.contact_point_response(veh)[:, 0]
    ref = _deck_under_wheel(beam, res, sc, road)
    if ct == 0:
        # P = P0 + k (r + w - z_u) is what the solver imposes: equal to round-off
        np.testing.assert_allclose(cp, ref, rtol=0, atol=1e-12 * np.max(np.abs(ref)))
    else:
        # the tyre dashpot: the solver takes the road rate from the piecewise-linear
        # road's slope, the trapezoidal rule from its samples: O(1) within a 5 cm road
        # interval, 0.8 % of the peak measured; 2 % bound
        assert np.max(np.abs(cp - ref)) < 0.02 * np.max(np.abs(ref))


def test_contact_point_matches_reduced_vehicle(beam):
    veh = vbi.vehicles.h20_44()
    res = vbi.simulate(vbi.Scenario(bridge=beam, vehicle=veh, speed=15.0), backend="planar")
    cp = res.contact_point_response(veh)          # the planar model is found by DOF names
    assert cp.shape == (res.t.size, 2)
    with pytest.raises(ValueError, match="one vehicle per pass"):
        res.contact_point_response([veh, veh])


def test_reconstruction_from_accelerations_smooth_road(beam):
    veh = vbi.vehicles.quarter_car()
    sc = vbi.Scenario(bridge=beam, vehicle=veh, speed=5.0, approach=10.0)
    res = vbi.simulate(sc, backend="modal")
    exact = res.contact_point_response(veh)
    # without a high-pass the double integration reproduces the Newmark states
    raw = db.contact_point_from_accelerations(res, veh, highpass=0.0)
    np.testing.assert_allclose(raw, exact, rtol=0, atol=1e-9 * np.max(np.abs(exact)))
    rec = db.contact_point_from_accelerations(res, veh, highpass=0.2, order=4)
    on = res.on_deck[:, 0]
    bx, brc = (db.band_pass(x, res.dt, (0.5, 20.0)) for x in (exact, rec))
    err = np.sqrt(np.mean((bx - brc)[on] ** 2)) / np.sqrt(np.mean(bx[on] ** 2))
    # the high-pass (0.2 Hz, order 4, zero phase) acting on the quasi-static deflection
    # pulse is the whole difference: measured 0.76 %
    assert err < 0.01


def test_integrate_trapezoid_exact_for_quadratic():
    t = np.linspace(0, 2, 2001)
    v, u = integrate(np.full_like(t, 3.0), t[1] - t[0])
    np.testing.assert_allclose(v, 3 * t, atol=1e-12)
    np.testing.assert_allclose(u, 1.5 * t**2, rtol=0, atol=1e-6)   # O(dt^2) cumulative


def test_axle_residual_cancels_the_road_off_the_deck():
    # rigid approach: both axles of a track see the same profile, the residual is the
    # vehicle's own transient only where the two wheels' states differ; on an identical
    # profile it is far below the contact-point signal
    br = vbi.bridges.beam(n_elements=20)
    veh = vbi.vehicles.h20_44()
    road = rs.tracks(rs.ISO8608("C"), offsets=[-0.915, 0.915], length=140.0, dx=0.05,
                     coherence="isotropic", seed=SEED)
    sc = vbi.Scenario(bridge=br, vehicle=veh, speed=15.0, road=road, approach=60.0)
    res = vbi.simulate(sc, backend="planar")
    cp = res.contact_point_response(veh)
    pairs = db.axle_pairs(res)
    assert len(pairs) == 1
    r = db.axle_residual(res, cp, *pairs[0])
    off = (~res.on_deck[:, 0]) & (~res.on_deck[:, 1]) & np.isfinite(r)
    # off the deck the contact point IS the road: the residual is interpolation error
    assert np.sqrt(np.mean(r[off] ** 2)) < 1e-3 * np.sqrt(np.mean(cp[off, 0] ** 2))
    assert np.any(np.abs(r[np.isfinite(r) & res.on_deck[:, 0]]) > 0)


def test_left_right_difference_identical_road_is_deck_twist():
    deck = vbi.bridges.slab(length=20.0, width=8.0, thickness=0.6, mesh=(16, 6))
    veh = vbi.vehicles.h20_44()
    road = rs.tracks(rs.ISO8608("C"), offsets=[1.085, 2.915], length=120.0, dx=0.05,
                     coherence="identical", seed=SEED)
    res = vbi.simulate(vbi.Scenario(bridge=deck, vehicle=veh, speed=15.0, road=road,
                                    lane_offset=2.0), backend="modal")
    cp = res.contact_point_response(veh)
    pairs = db.left_right_pairs(res)
    assert len(pairs) == 2
    d = db.left_right_difference(cp, pairs)
    off = ~res.on_deck.any(axis=1)
    # one profile under both sides: zero off the deck (up to the deck-edge sample, where
    # a wheel within the on-deck tolerance already feels the deck: 2e-9 m)
    np.testing.assert_allclose(d[off], 0.0, atol=1e-6 * np.max(np.abs(cp)))
    assert np.max(np.abs(d[res.on_deck.all(axis=1)])) > 0   # the eccentric lane twists it


def test_accelerometer_noise_density_and_pairing():
    s = sensors.Accelerometer(noise_density=1e-3, sampling_rate=200.0, antialias=None)
    t = np.arange(0, 100.0, 1e-3)
    ss = np.random.SeedSequence(SEED, spawn_key=(3,))
    _, x, _ = s.measure(t, np.zeros_like(t), sensors.sensor_seed(ss, 0))
    sigma = 1e-3 * math.sqrt(100.0)
    # sample std of 20001 Gaussian values: relative standard error 1/sqrt(2 n) = 0.5 %
    assert abs(np.std(x) / sigma - 1) < 5 * 0.005
    _, x2, _ = s.measure(t, np.zeros_like(t), sensors.sensor_seed(ss, 0))
    _, x3, _ = s.measure(t, np.zeros_like(t), sensors.sensor_seed(ss, 1))
    np.testing.assert_array_equal(x, x2)                  # same sample, same channel
    assert abs(np.corrcoef(x, x3)[0, 1]) < 5 / math.sqrt(x.size)   # independent channel


def test_accelerometer_antialias_quantisation_and_position():
    t = np.arange(0, 20.0, 1e-4)
    fs = 100.0
    s = sensors.Accelerometer(sampling_rate=fs, antialias=0.4, antialias_order=8,
                              resolution=1e-3, position_error=0.5)
    # 80 Hz is above Nyquist (50 Hz): the order-8 filter at 40 Hz takes it down by
    # (80/40)^8 = 256 (48 dB); a 5 Hz tone passes unchanged (|H| > 0.999)
    _, hi, dx = s.measure(t, np.sin(2 * np.pi * 80 * t), seed=SEED)
    _, lo, _ = s.measure(t, np.sin(2 * np.pi * 5 * t), seed=SEED)
    assert np.max(np.abs(hi[200:])) < 1.5 / 256 + 1e-3
    assert abs(np.max(np.abs(lo[200:])) - 1) < 2e-3
    np.testing.assert_allclose(lo / 1e-3, np.round(lo / 1e-3), atol=1e-9)  # on the grid
    assert dx != 0.0
    with pytest.raises(ValueError, match="sampling_rate"):
        sensors.Accelerometer(sampling_rate=-1.0)
    with pytest.raises(ValueError, match="unknown key"):
        sensors.Accelerometer.from_table({"noise": 1.0})


def test_peak_frequency_resolution():
    rng = np.random.default_rng(SEED)
    dt, T = 0.005, 4.0
    t = np.arange(0, T, dt)
    f0 = 4.37
    x = np.sin(2 * np.pi * f0 * t) + 0.01 * rng.standard_normal(t.size)
    # a clean tone is located to a small fraction of the resolution 1/T
    assert abs(identify.peak_frequency(x, dt, (2.0, 8.0)) - f0) < 0.05 / T
    assert math.isnan(identify.peak_frequency(x, dt, (4.0, 4.1)))   # too narrow a band


def test_yang_lin_yau_peaks_fast():
    cases = pytest.importorskip("validation.cases_driveby")
    c = cases.yly_check(5.0)
    # within the record's resolution 1/T (peaks measured 0.0004 and 0.004 / T)
    assert c["err_bridge"] < 1 and c["err_vehicle"] < 1 and c["err_driving"] < 1
    assert c["rms_q"] < 0.01       # interaction neglected by the closed form: 0.2 %
    f = identify.yang_lin_yau_frequencies(4.0, 5.0, 25.0)
    assert f == {"driving": 0.2, "bridge_minus": 3.9, "bridge_plus": 4.1}


def test_auc_against_mann_whitney():
    stats = pytest.importorskip("scipy.stats")
    rng = np.random.default_rng(SEED)
    h, d = rng.normal(0, 1, 40), rng.normal(0.8, 1, 35)
    u = stats.mannwhitneyu(d, h, alternative="greater").statistic
    assert identify.roc_auc(h, d) == pytest.approx(u / (40 * 35), rel=1e-12)
    assert identify.roc_auc([0, 1], [2, 3]) == 1.0
    assert identify.roc_auc([1, 1], [1, 1]) == 0.5
    lo, hi = identify.auc_interval(h, d, seed=SEED, n_boot=500)
    assert lo < identify.roc_auc(h, d) < hi
    assert (lo, hi) == identify.auc_interval(h, d, seed=SEED, n_boot=500)   # seeded
    fpr, tpr = identify.roc_curve(h, d)
    assert fpr[0] == tpr[0] == 0 and fpr[-1] == tpr[-1] == 1
    # the area under the step curve is the Mann-Whitney AUC (no ties here)
    assert np.sum(np.diff(fpr) * 0.5 * (tpr[1:] + tpr[:-1])) == pytest.approx(
        identify.roc_auc(h, d), rel=1e-12)
    diff, dlo, dhi = identify.paired_auc_difference(h[:35], d, h[:35], d, seed=SEED,
                                                    n_boot=200)
    assert diff == 0 and dlo == 0 and dhi == 0


TINY_TOML = """
[study]
name = "tiny-driveby"
seed = 20261222
samples = 2
[grid]
speeds = [12.0]
descriptions = ["identical", "isotropic"]
backends = ["modal"]
[road]
class = "A"
[bridge]
type = "girder_bridge"
mesh = [10, 8]
[vehicle]
type = "h20_44"
lane_offset = 1.8
[driveby]
classes = ["A", "B"]
band = [3.0, 7.0]
[[driveby.damage]]
case = "healthy"
[[driveby.damage]]
case = "girder"
alpha = 0.3
index = 2
"""


def _tiny_benchmark(samples=1):
    return {
        "study": {"name": "tiny-driveby", "seed": SEED, "samples": samples},
        "grid": {"speeds": [12.0], "descriptions": ["identical", "isotropic"],
                 "backends": ["modal"]},
        "road": {"class": "A", "dx": 0.05},
        "bridge": {"type": "girder_bridge", "mesh": [10, 8], "damping": 0.02},
        "vehicle": {"type": "h20_44", "lane_offset": 1.8},
        "driveby": {"classes": ["A", "B"], "band": [3.0, 7.0],
                    "damage": [{"case": "healthy"}, {"case": "modulus", "alpha": 0.19}],
                    "sensor": {"noise_density": 1e-3, "sampling_rate": 200.0}},
    }


def test_driveby_task_features_and_labels():
    from vbi_backends.driveby.benchmark import driveby_study, driveby_task
    from vbi_backends.study import Task

    study, cfg = driveby_study(_tiny_benchmark())
    assert cfg.labels == ("healthy", "modulus_alpha0.19")
    task = Task((0, 0, 0, 0), 0, 12.0, "identical", "modal")
    out = driveby_task(study, task, config=study.task_options["config"])
    # a uniform modulus loss of 19 %: f_true scales by sqrt(0.81) = 0.9 (eigen round-off)
    for c in ("A", "B"):
        assert out[f"f_true@{c}@modulus_alpha0.19"] == pytest.approx(
            0.9 * out[f"f_true@{c}@healthy"], rel=1e-9)
    wheels = {"a0L", "a0R", "a1L", "a1R"}
    assert {k.split("@")[0][len("f_sensor_"):] for k in out if k.startswith("f_sensor_")} \
        == wheels
    # the identified peak is a number inside the band, or NaN where the band holds no
    # interior maximum (on class A the road may put the largest peak at the band's edge)
    f_ex = [out[f"f_exact_{w}@{c}@{s}"] for w in wheels for c in ("A", "B")
            for s in cfg.labels]
    assert all(math.isnan(f) or 3.0 < f < 7.0 for f in f_ex)
    smooth = dict(_tiny_benchmark(), driveby={**_tiny_benchmark()["driveby"],
                                              "classes": ["smooth"]})
    s_study, _ = driveby_study(smooth)
    s_out = driveby_task(s_study, task, config=s_study.task_options["config"])
    # on a smooth road the exact contact point of every wheel carries the bridge peak:
    # the components f_b -+ v / (2 L) (Yang, Lin & Yau 2004), each known to the record's
    # resolution 1 / T, T = L / v on the deck
    span, v = 25.0, 12.0
    for w in wheels:
        assert s_out[f"f_exact_{w}@smooth@healthy"] == pytest.approx(
            s_out["f_true@smooth@healthy"], abs=v / (2 * span) + v / span)
    sig = [out[f"sig_a0L_{k:03d}@A@healthy"] for k in range(128)]
    assert np.all(np.isfinite(sig)) and np.std(sig) > 0
    assert out == driveby_task(study, task, config=study.task_options["config"])  # seeded


def test_driveby_config_errors():
    from vbi_backends.driveby.benchmark import parse_config

    with pytest.raises(ValueError, match="first state must be"):
        parse_config({"damage": [{"case": "modulus", "alpha": 0.1}]})
    with pytest.raises(ValueError, match="unknown key"):
        parse_config({"classes": ["A"], "speed": 3})
    with pytest.raises(ValueError, match="ISO 8608"):
        parse_config({"classes": ["Z"]})
    with pytest.raises(ValueError, match="band"):
        parse_config({"band": [5.0, 2.0]})
    assert parse_config({"classes": ["smooth", "C"]}).classes == ("smooth", "C")


@pytest.mark.slow
def test_driveby_cli_same_bytes_for_any_worker_count(tmp_path):
    from vbi_backends.cli import main

    f = tmp_path / "tiny.toml"
    f.write_text(TINY_TOML)
    assert main(["driveby", str(f), "-o", str(tmp_path / "w1"), "--workers", "1",
                 "--no-figures"]) == 0
    assert main(["driveby", str(f), "-o", str(tmp_path / "w2"), "--workers", "2",
                 "--no-figures"]) == 0
    for name in ("dataset.csv", "dataset.npz", "report.md", "study/metrics.csv"):
        assert (tmp_path / "w1" / name).read_bytes() == (tmp_path / "w2" / name).read_bytes()
    before = (tmp_path / "w1" / "dataset.npz").read_bytes()
    assert main(["driveby", str(f), "-o", str(tmp_path / "w1"), "--no-figures"]) == 0  # resume
    assert (tmp_path / "w1" / "dataset.npz").read_bytes() == before
    d = np.load(tmp_path / "w1" / "dataset.npz")
    assert d["damage"].size == 2 * 2 * 2 * 2      # samples x descriptions x classes x damage
    assert d["signals"].shape == (16, 4, 128)


def test_driveby_template_prints(capsys):
    from vbi_backends.cli import main

    assert main(["driveby", "--template"]) == 0
    assert "[driveby]" in capsys.readouterr().out


def test_driveby_cli_bad_input_one_line_no_output(tmp_path, capsys):
    from vbi_backends.cli import main

    f = tmp_path / "bad.toml"
    f.write_text(TINY_TOML.replace('band = [3.0, 7.0]', 'band = [3.0, 7.0]\nspeed = 3'))
    out = tmp_path / "out"
    assert main(["driveby", str(f), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown key" in err[0] and "speed" in err[0]
    assert not out.exists()
    assert main(["driveby", str(tmp_path / "missing.toml")]) == 2


GRID_TOML = """
[study]
name = "grid-driveby"
seed = 20261222
samples = 1
[grid]
speeds = [12.0]
descriptions = ["isotropic"]
backends = ["modal"]
vehicles = ["h20_44", "hs20_44"]
lane_offsets = [-1.8, 1.8]
[road]
class = "A"
[bridge]
type = "girder_bridge"
mesh = [10, 8]
[driveby]
classes = ["smooth"]
band = [3.0, 7.0]
[[driveby.damage]]
case = "healthy"
[[driveby.damage]]
case = "modulus"
alpha = 0.19
"""


@pytest.mark.slow
def test_driveby_cli_vehicle_and_lane_grids(tmp_path):
    # [grid] vehicles x lane_offsets: every (vehicle, lane) pair is a row group of the
    # dataset with its own columns, and the bridge's true frequency obeys the exact
    # sqrt(1 - alpha) scaling of a uniform modulus loss in every one of them
    from vbi_backends.cli import main

    (tmp_path / "grid.toml").write_text(GRID_TOML)
    argv = ["driveby", str(tmp_path / "grid.toml"), "-o", str(tmp_path / "out")]
    assert main([*argv, "--workers", "1", "--no-figures"]) == 0
    d = np.load(tmp_path / "out" / "dataset.npz")
    assert d["damage"].size == 2 * 2 * 2                  # vehicles x lanes x damage states
    pairs = {(str(v), float(ln)) for v, ln in zip(d["vehicle"], d["lane"])}
    assert pairs == {(v, ln) for v in ("h20_44", "hs20_44") for ln in (-1.8, 1.8)}
    healthy, damaged = d["damage"] == "healthy", d["damage"] != "healthy"
    np.testing.assert_allclose(d["f_true"][damaged], 0.9 * d["f_true"][healthy], rtol=1e-9)
    text = (tmp_path / "out" / "data_dictionary.md").read_text()
    assert "vehicle" in text and "lane" in text


def test_dataset_keeps_the_lane_grid():
    # the study names the lane column lane_offset; the dataset's dimension is "lane"
    from vbi_backends.driveby.dataset import long_table

    metrics = {"sample": np.array([0, 0]), "speed": np.array([12.0, 12.0]),
               "vehicle": np.array(["h20_44", "h20_44"]),
               "lane_offset": np.array([-1.8, 1.8]),
               "f_true@A@healthy": np.array([4.8, 4.9])}
    t = long_table(metrics, ["A"], ["healthy"], 4.84)
    np.testing.assert_array_equal(t["lane"], [-1.8, 1.8])
    np.testing.assert_array_equal(t["f_true"], [4.8, 4.9])
    assert "lane_offset" in metrics                        # the caller's table is kept
