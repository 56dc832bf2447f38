"""Framework: registry and plug-ins, Scenario validation, Result metrics and I/O."""

from __future__ import annotations

import importlib.util
import math
import textwrap
from types import SimpleNamespace

import numpy as np
import pytest

import vbi_backends as vbi
from vbi_backends.backends import UnknownOptionWarning
from vbi_backends.result import wk_filter, wk_gain


@pytest.fixture(scope="module")
def beam():
    return vbi.bridges.beam(spans=[20.0], EI=2e10, mass_per_length=1e4, n_elements=20)


@pytest.fixture(scope="module")
def sc(beam):
    return vbi.Scenario(bridge=beam, vehicle=vbi.vehicles.sprung_mass(), speed=20.0)


# ---- registry ----------------------------------------------------------------------------
def test_builtin_backends_listed():
    names = vbi.backends()
    assert {"planar", "vertical"} <= set(names)
    for name, mod in (("coupled-fem", "vbi_backends.backends.coupled_fem"),
                      ("modal", "vbi_backends.backends.modal")):
        if importlib.util.find_spec(mod) is not None:
            try:
                importlib.import_module(mod)
            except Exception:  # module exists but not importable yet: not listed
                assert name not in names
            else:
                assert name in names


def test_unknown_backend_lists_registered(sc):
    with pytest.raises(ValueError, match=r"backend must be one of .*planar.*vertical"):
        vbi.simulate(sc, backend="no-such-backend")


def test_unknown_option_warns(sc):
    with pytest.warns(UnknownOptionWarning, match="no_such_option"):
        res = vbi.simulate(sc, "planar", no_such_option=3)
    assert "no_such_option" not in res.metadata["options"]
    with pytest.raises(ValueError, match="alpha"):
        vbi.simulate(sc, "planar", alpha=0.5)


def test_backend_class_and_runtime_registration(sc):
    from vbi_backends.backends.planar import PlanarBackend

    class Doubled(PlanarBackend):
        name = "doubled-test"

    res = vbi.simulate(sc, Doubled)
    assert res.metadata["backend"] == "doubled-test"
    vbi.register("doubled-test", Doubled)
    assert "doubled-test" in vbi.backends()
    with pytest.raises(ValueError, match="Backend subclass"):
        vbi.register("bad", dict)


def test_entry_point_plugin(tmp_path, monkeypatch, sc):
    """A third-party backend installed as a distribution with an entry point."""
    (tmp_path / "vbi_demo_plugin.py").write_text(textwrap.dedent("""
        from vbi_backends.backends.vertical import VerticalBackend

        class DemoBackend(VerticalBackend):
            name = "demo-plugin"
            description = "test plug-in"
    """))
    dist = tmp_path / "vbi_demo_plugin-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: vbi-demo-plugin\n"
                                   "Version: 0.1\n")
    (dist / "entry_points.txt").write_text(
        "[vbi_backends]\ndemo-plugin = vbi_demo_plugin:DemoBackend\n"
        "broken-plugin = vbi_demo_missing:Nothing\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    names = vbi.backends()
    assert "demo-plugin" in names
    assert "broken-plugin" not in names  # broken plug-ins are skipped, not fatal
    res = vbi.simulate(sc, "demo-plugin")
    assert res.metadata["backend"] == "demo-plugin"
    with pytest.raises(ValueError, match="cannot be loaded"):
        vbi.get_backend("broken-plugin")


def test_register_refuses_a_taken_name_unless_replace(sc):
    from vbi_backends.backends import _RUNTIME
    from vbi_backends.backends.planar import PlanarBackend
    from vbi_backends.backends.vertical import VerticalBackend

    class Mine(VerticalBackend):
        name = "planar"

    with pytest.raises(ValueError, match=r"'planar' is already taken \(a built-in backend\)"):
        vbi.register("planar", Mine)
    assert vbi.get_backend("planar") is PlanarBackend            # not silently replaced
    vbi.register("mine-test", Mine)
    vbi.register("mine-test", Mine)                              # same class again: fine
    with pytest.raises(ValueError, match="already taken \\(registered\\)"):
        vbi.register("mine-test", PlanarBackend)
    try:
        vbi.register("planar", Mine, replace=True)
        assert vbi.get_backend("planar") is Mine
    finally:
        _RUNTIME.pop("planar", None)
        _RUNTIME.pop("mine-test", None)
    assert vbi.get_backend("planar") is PlanarBackend


def test_entry_point_clashing_with_a_builtin_warns_once(tmp_path, monkeypatch, caplog):
    import logging
    import sys

    from vbi_backends.cli import main

    registry = sys.modules["vbi_backends.backends"]   # (the package attribute is a function)

    dist = tmp_path / "vbi_clash_plugin-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: vbi-clash-plugin\n"
                                   "Version: 0.1\n")
    (dist / "entry_points.txt").write_text("[vbi_backends]\nplanar = vbi_clash:Nothing\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(registry, "_WARNED", set())
    with caplog.at_level(logging.WARNING, logger="vbi_backends"):
        assert main(["backends"]) == 0
        vbi.backends()
    hits = [r for r in caplog.records if "ignored: the name is a built-in" in r.getMessage()]
    assert len(hits) == 1 and "'planar'" in hits[0].getMessage()
    assert vbi.get_backend("planar").__module__ == "vbi_backends.backends.planar"


def test_backend_docstring_names_the_attribute_the_code_reads():
    from vbi_backends.backends.base import Backend

    doc = Backend.__doc__
    assert "``default_options``" in doc and hasattr(Backend, "default_options")
    assert "``options`` (dict" not in doc


def test_result_points_off_the_bridge_are_refused(sc):
    res = vbi.simulate(sc, "vertical")
    assert res.dof_history is not None                    # unrecorded points are available
    x = 7.0                                               # an unrecorded deck point
    row = sc.bridge.deck_interpolation(np.array([x]), np.array([0.0]))
    # same operation (row @ history) on both sides, one machine: bit-identical
    np.testing.assert_array_equal(res.bridge_displacement(x),
                                  np.asarray(row @ res.dof_history.T).ravel())
    with pytest.raises(ValueError, match=r"x = 100 m is off the bridge: .*\[0, 20\] m"):
        res.bridge_displacement(100.0)
    with pytest.raises(ValueError, match=r"x = -1 m is off the bridge"):
        res.bridge_displacement(-1.0)
    with pytest.raises(ValueError, match=r"x = 100 m is off the bridge"):
        res.bending_moment(100.0)


# ---- scenario validation ------------------------------------------------------------------
def test_scenario_bad_input(beam):
    veh = vbi.vehicles.h20_44()
    with pytest.raises(ValueError, match="speed"):
        vbi.Scenario(bridge=beam, vehicle=veh, speed=-1.0)
    with pytest.raises(ValueError, match="speed"):
        vbi.Scenario(bridge=beam, vehicle=veh, speed=0.0)
    with pytest.raises(ValueError, match="dt"):
        vbi.Scenario(bridge=beam, vehicle=veh, speed=10.0, dt=0.0)
    with pytest.raises(ValueError, match="approach"):
        vbi.Scenario(bridge=beam, vehicle=veh, speed=10.0, approach=1.0)
    with pytest.raises(ValueError, match="bridge"):
        vbi.Scenario(bridge="beam", vehicle=veh, speed=10.0)
    with pytest.raises(ValueError, match="vehicle"):
        vbi.Scenario(bridge=beam)
    x = np.arange(0.0, 20.0, 0.1)
    with pytest.raises(ValueError, match="road too short"):
        vbi.Scenario(bridge=beam, vehicle=veh, speed=10.0, road=SimpleNamespace(x=x, z=0 * x))
    with pytest.raises(ValueError, match="Bump length"):
        vbi.Bump(x=3.0, height=0.01, length=0.0)
    with pytest.raises(ValueError, match="shape"):
        vbi.Bump(x=3.0, height=0.01, length=1.0, shape="triangle")
    with pytest.raises(ValueError, match="output_points"):
        vbi.Scenario(bridge=beam, vehicle=veh, speed=10.0, output_points=[30.0])


def test_lane_offset_off_deck():
    deck = vbi.bridges.beam(spans=[20.0])
    deck.y_min, deck.y_max = -3.0, 3.0  # give the beam a width for this check
    veh = vbi.vehicles.h20_44()
    vbi.Scenario(bridge=deck, vehicle=veh, speed=10.0, lane_offset=2.0)
    with pytest.raises(ValueError, match="lane_offset"):
        vbi.Scenario(bridge=deck, vehicle=veh, speed=10.0, lane_offset=2.2)


def test_time_step_rule_and_bound(beam):
    veh = vbi.vehicles.quarter_car()
    sc = vbi.Scenario(bridge=beam, vehicle=veh, speed=10.0)
    f_max = max(veh.eigenfrequencies().max(), beam.eigen(5)[0].max())
    dt, dt_max = sc.time_step()
    assert dt == pytest.approx(1 / (20 * f_max), rel=1e-12)
    assert dt_max == pytest.approx(1 / (10 * f_max), rel=1e-12)
    coarse = vbi.Scenario(bridge=beam, vehicle=veh, speed=10.0, dt=2 * dt_max)
    with pytest.raises(ValueError, match=r"too coarse.*1/\(10 f_max\)"):
        vbi.simulate(coarse)


def test_road_tracks_out_of_range(beam):
    x = np.arange(0.0, 60.0, 0.1)
    tracks = SimpleNamespace(x=x, y=np.array([-0.5, 0.5]), z=np.zeros((2, len(x))))
    sc = vbi.Scenario(bridge=beam, vehicle=vbi.vehicles.h20_44(), speed=10.0, road=tracks)
    with pytest.raises(ValueError, match="tracks cover y"):
        vbi.simulate(sc)


# ---- result --------------------------------------------------------------------------------
def test_result_roundtrip_and_metrics(tmp_path, beam):
    bump = vbi.Bump(x=14.0, height=0.03, length=0.4)
    sc = vbi.Scenario(bridge=beam, vehicle=vbi.vehicles.h20_44(), speed=15.0, bumps=[bump],
                      approach=10.0, output_points=[(5.0, 0.0)])
    res = vbi.simulate(sc)
    nt = len(res.t)
    assert res.contact_force.shape == (nt, 2) and res.in_contact.shape == (nt, 2)
    assert res.vehicle_displacement.shape == (nt, 4)
    assert res.vehicle_dofs[0] == "0:body.bounce"
    assert np.all(res.contact_force >= 0)
    assert res.bridge_displacement(5.0).shape == (nt,)
    # full DOF history kept for this small model: any point can be queried, and agrees
    # with the recorded output rows
    np.testing.assert_allclose(res.bridge_displacement(10.0 + 1e-3 * 0),
                               res.displacement[:, 0], rtol=1e-12)
    res.bridge_displacement(7.3)
    assert res.daf() > 1.0
    dlc = res.dlc()
    assert dlc.shape == (2,) and np.all(dlc > 0)
    raw = res.body_acceleration_rms()
    wk = res.body_acceleration_rms(weighted=True)
    assert raw > 0 and wk > 0
    lo = res.liftoff()
    assert lo.count.shape == (2,)
    path = tmp_path / "r.npz"
    res.to_npz(path)
    back = vbi.Result.from_npz(path)
    np.testing.assert_array_equal(back.contact_force, res.contact_force)   # NPZ: exact copy
    assert back.metadata["backend"] == "planar"
    assert back.daf() == pytest.approx(res.daf())
    with pytest.raises(ValueError, match="not recorded"):
        back.bridge_displacement(7.3)
    with pytest.raises(ValueError, match="quantity"):
        res.daf("rotation")
    assert res.daf("moment", 10.0) > 0
    fig = res.plot(tmp_path / "r.png")
    assert (tmp_path / "r.png").stat().st_size > 1000 and fig is not None


def test_liftoff_counting_synthetic():
    t = np.arange(10) * 0.1
    contact = np.ones((10, 1), dtype=bool)
    contact[2:4, 0] = False
    contact[7, 0] = False
    z = np.zeros((10, 1))
    res = vbi.Result(t=t, wheel_x=z, wheel_y=np.zeros(1), on_deck=contact | True,
                     contact_force=z + 1, in_contact=contact, static_wheel_load=np.ones(1),
                     wheel_pass=np.zeros(1, int), vehicle_dofs=(),
                     vehicle_displacement=np.zeros((10, 0)),
                     vehicle_acceleration=np.zeros((10, 0)), comfort_dofs=np.array([-1]),
                     output_x=np.zeros(1), output_y=np.zeros(1), displacement=z,
                     static_displacement=z + 1)
    lo = res.liftoff()
    assert lo.count[0] == 2
    assert lo.duration[0] == pytest.approx(0.3)
    assert lo.intervals[0] == [(pytest.approx(0.2), pytest.approx(0.3)),
                               (pytest.approx(0.7), pytest.approx(0.7))]


# ISO 2631-1 Table 3, Wk weighting factors (x 1000)
_WK_TABLE = {0.5: 418, 1.0: 482, 2.0: 531, 4.0: 967, 6.3: 1054, 8.0: 1036, 12.5: 902,
             20.0: 636, 40.0: 314, 80.0: 132}


@pytest.mark.parametrize("f, w1000", _WK_TABLE.items())
def test_wk_analog_gain_vs_iso_table(f, w1000):
    # the table gives 3 significant digits of the exact analog weighting: 0.5 % tolerance
    assert wk_gain(f) == pytest.approx(w1000 / 1000, rel=5e-3)


@pytest.mark.parametrize("f", [1.0, 4.0, 8.0])
def test_wk_digital_filter_gain(f):
    dt = 1e-3
    t = np.arange(0, 60.0, dt)
    y = wk_filter(np.sin(2 * math.pi * f * t), dt)
    steady = y[len(t) // 2:]
    gain = math.sqrt(2) * np.sqrt(np.mean(steady**2))
    # bilinear transform frequency warping at f/fs <= 0.008: (pi f dt)^2/3 < 2e-4; the RMS
    # over a whole number of periods: 1e-3 leaves margin
    assert gain == pytest.approx(wk_gain(f), rel=2e-3)


def test_tyre_envelopment_moving_average():
    from vbi_backends.contact import road_elevation

    x = np.arange(0.0, 50.0, 0.01)
    k = 2 * math.pi / 0.8  # 0.8 m wavelength
    road = SimpleNamespace(x=x, z=1e-3 * np.sin(k * x))
    lc = 0.3
    xs = np.linspace(10.0, 11.0, 17)
    z, _ = road_elevation(road, (), xs, np.zeros_like(xs), envelopment=lc)
    # continuous moving average of a sinusoid: sin(k x) * sin(k lc/2) / (k lc/2); errors:
    # linear interpolation of the 0.01 m sampled profile (k dx)^2/8 = 7.7e-4 of the
    # amplitude, midpoint rule with 60 points (k h)^2/24 = 6e-5
    expect = 1e-3 * np.sin(k * xs) * math.sin(k * lc / 2) / (k * lc / 2)
    np.testing.assert_allclose(z, expect, atol=1e-3 * 1e-3)
    assert np.max(np.abs(z)) < 0.9 * 1e-3  # visibly smoothed (factor 0.85)
    # a bump shorter than the contact patch is flattened to height * length / lc (area)
    bump = vbi.Bump(x=5.0, height=0.02, length=0.1, shape="rectangular")
    zb, _ = road_elevation(None, [bump], np.array([5.0]), np.zeros(1), envelopment=0.4)
    assert zb[0] == pytest.approx(0.02 * 0.1 / 0.4, rel=0.07)  # 16-point midpoint rule


def test_scenario_replace_does_not_share_cache(beam):
    import dataclasses

    sc = vbi.Scenario(bridge=beam, vehicle=vbi.vehicles.sprung_mass(), speed=20.0)
    f1 = sc.bridge_frequencies()
    stiffer = vbi.bridges.beam(spans=[20.0], EI=8e10, mass_per_length=1e4, n_elements=20)
    sc2 = dataclasses.replace(sc, bridge=stiffer)
    # EI x 4 -> frequencies x 2 (exact scaling of the same mesh)
    np.testing.assert_allclose(sc2.bridge_frequencies(), 2 * f1, rtol=1e-10)


def test_scenario_replace_shorthand(beam):
    import dataclasses

    sc = vbi.Scenario(bridge=beam, vehicle=vbi.vehicles.sprung_mass(), speed=20.0)
    fast = dataclasses.replace(sc, speed=30.0)
    assert fast.passes[0].speed == 30.0 and len(fast.passes) == 1
    other = dataclasses.replace(sc, vehicle=vbi.vehicles.quarter_car())
    assert other.passes[0].vehicle.name == "quarter car"
    with pytest.raises(ValueError, match="not both"):
        dataclasses.replace(sc, passes=[vbi.VehiclePass(vbi.vehicles.sprung_mass(), 10.0)])
    multi = vbi.Scenario(bridge=beam, passes=[vbi.VehiclePass(vbi.vehicles.sprung_mass(), 10.0)])
    assert dataclasses.replace(multi, gravity=9.8).passes == multi.passes
