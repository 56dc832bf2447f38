"""Articulated vehicles (fifth-wheel hitch), walking-beam axle groups and the library
vehicles, against hand statics and an independent assembly written in this file."""

from __future__ import annotations

import math
from importlib import resources

import numpy as np
import pytest
import scipy.linalg as sla
import tomllib

from vbi_backends import vehicles
from vbi_backends.vehicles import BodySpec, HitchSpec, SpringSpec, VehicleSpec, WheelSpec

G = 9.81
KIP = 4448.2216152605  # N


def raw(name: str) -> dict:
    text = resources.files("vbi_backends.vehicles").joinpath("data", f"{name}.toml").read_text()
    return tomllib.loads(text)


def ys(t: dict) -> list[float]:
    y = t.get("y", 0.0)
    return [float(v) for v in (y if isinstance(y, list) else [y])]


# ---- an independent 3D assembly: full coordinates, joints as penalty springs --------------
def penalty_assembly(data: dict, kp: float) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                         np.ndarray, np.ndarray]:
    """M, K (tyres included), the weight vector, the wheel rows and tyre stiffnesses of
    the vehicle of TOML ``data`` in FULL coordinates (bounce, pitch, roll of every body
    that has them); every hitch / axle-group pin is a pair of vertical springs ``kp`` at
    (x, +-1 m) between the two bodies (vertical and roll coupling) or, for a roll-free
    joint or bodies without roll, one spring at (x, 0)."""
    bodies = [dict(b) for b in data.get("body", [])]
    springs = [dict(s) for s in data.get("spring", [])]
    joints = [dict(h) for h in data.get("hitch", [])]
    for grp in data.get("axle_group", []):
        axles = [b for b in bodies if b["name"] in grp["axles"]]
        x = grp.get("x", np.mean([b["x"] for b in axles]))
        bodies.append({"name": grp["name"], "mass": grp["mass"], "x": x,
                       "pitch_inertia": grp["pitch_inertia"],
                       **({"roll_inertia": grp["roll_inertia"]} if "roll_inertia" in grp else {})})
        springs.append({"a": grp["body"], "b": grp["name"], "x": x, "y": grp["y"],
                        "k": grp["k"]})
        joints += [{"a": grp["name"], "b": b["name"], "x": b["x"], "roll": True}
                   for b in axles]
    idx, mdiag = {}, []
    for b in bodies:
        for dof, key in (("z", "mass"), ("p", "pitch_inertia"), ("r", "roll_inertia")):
            if key in b:
                idx[(b["name"], dof)] = len(mdiag)
                mdiag.append(b[key])
    n = len(mdiag)
    bx = {b["name"]: b.get("x", 0.0) for b in bodies}

    def point(name: str, x: float, y: float) -> np.ndarray:
        r = np.zeros(n)
        r[idx[(name, "z")]] = 1.0
        if (name, "p") in idx:
            r[idx[(name, "p")]] = x - bx[name]
        if (name, "r") in idx:
            r[idx[(name, "r")]] = y
        return r

    K = np.zeros((n, n))
    for s in springs:
        for y in ys(s):
            d = point(s["a"], s["x"], y) - point(s["b"], s["x"], y)
            K += s["k"] * np.outer(d, d)
    for h in joints:
        both_roll = (h["a"], "r") in idx and (h["b"], "r") in idx
        for y in ((1.0, -1.0) if h.get("roll", True) and both_roll else (0.0,)):
            d = point(h["a"], h["x"], y) - point(h["b"], h["x"], y)
            K += kp * np.outer(d, d)
    rows, kts = [], []
    for w in data["wheel"]:
        for y in ys(w):
            rows.append(point(w["body"], w.get("x", 0.0), y))
            kts.append(w["kt"])
    Wr, kt = np.array(rows), np.array(kts)
    K += Wr.T @ (kt[:, None] * Wr)
    weight = np.zeros(n)
    for b in bodies:
        weight[idx[(b["name"], "z")]] = b["mass"]
    return np.diag(mdiag), K, weight, Wr, kt


DYNAMIC = [n for n in vehicles.available() if "body" in raw(n)]


@pytest.mark.parametrize("name", DYNAMIC)
def test_library_eigenfrequencies_vs_penalty_assembly(name):
    """Reduced coordinates vs full coordinates with penalty joints: by Rayleigh's
    principle the penalty system's frequencies lie BELOW the constrained ones and
    converge as O(k_system / kp); kp = 1e6 x the stiffest spring gives ~1e-6 relative
    error (round-off with this conditioning ~1e-8), so 1e-5 is far inside the 0.1 %
    of the issue and still fails for any wrong inertia or lever arm."""
    veh = vehicles.load(name)
    data = raw(name)
    kmax = max([s["k"] for s in data.get("spring", [])] + [w["kt"] for w in data["wheel"]])
    M, K, _, _, _ = penalty_assembly(data, 1e6 * kmax)
    lam = sla.eigh(K, M, eigvals_only=True)
    f_pen = np.sqrt(lam[:veh.n_dof]) / (2 * math.pi)   # the penalty modes are far above
    f = veh.eigenfrequencies()
    np.testing.assert_allclose(f, f_pen, rtol=1e-5)
    assert np.all(f_pen <= f * (1 + 1e-7))      # below, up to the round-off above
    # the penalty modes (one per eliminated coordinate) are the only others, far above
    assert len(lam) - veh.n_dof == veh.constraint_map.shape[0] - veh.n_dof
    if len(lam) > veh.n_dof:
        assert np.sqrt(lam[veh.n_dof]) / (2 * math.pi) > 50 * f.max()


@pytest.mark.parametrize("name", vehicles.available())
def test_library_static_loads_vs_independent_statics(name):
    """Every library vehicle: the wheel loads balance its weight (moving forces: the
    forces of the file) and equal the static solve of the independent penalty assembly
    (penalty error ~ k / kp = 1e-8)."""
    veh = vehicles.load(name)
    data = raw(name)
    p0 = veh.static_wheel_loads(G)
    if "body" not in data:
        forces = [w["force"] for w in data["wheel"] for _ in ys(w)]
        np.testing.assert_array_equal(p0, forces)   # the file's numbers, copied
        return
    assert p0.sum() == pytest.approx(G * sum(b["mass"] for b in data["body"]) +
                                     G * sum(g["mass"] for g in data.get("axle_group", [])),
                                     rel=1e-12)
    kmax = max([s["k"] for s in data.get("spring", [])] + [w["kt"] for w in data["wheel"]])
    _, K, weight, Wr, kt = penalty_assembly(data, 1e8 * kmax)
    q = np.linalg.solve(K, -G * weight)
    np.testing.assert_allclose(p0, -kt * (Wr @ q), rtol=1e-6)


def test_hs20_44_static_axle_loads_by_hand():
    """Moment balance of the semitrailer about the hitch, then of the tractor about the
    front axle, with the masses of the TOML file: exact to round-off."""
    d = {b["name"]: b for b in raw("hs20_44")["body"]}
    tr, tc = d["trailer"], d["tractor"]
    xh, xd, xt = -4.27, -4.27, -8.54
    r_trailer_axle = G * tr["mass"] * (tr["x"] - xh) / (xt - xh)
    hitch = G * tr["mass"] - r_trailer_axle
    # tractor: supports at the front axle (x = 0) and the drive axle; loads W1 at x1, hitch
    r_drive = (G * tc["mass"] * tc["x"] + hitch * xh) / xd
    r_front = G * tc["mass"] + hitch - r_drive
    axle = [r_front + G * d["front_axle"]["mass"], r_drive + G * d["drive_axle"]["mass"],
            r_trailer_axle + G * d["trailer_axle"]["mass"]]
    veh = vehicles.hs20_44()
    p0 = veh.static_wheel_loads(G)
    np.testing.assert_allclose(p0.reshape(3, 2).sum(axis=1), axle, rtol=1e-12)
    np.testing.assert_allclose(p0[::2], p0[1::2], rtol=1e-12)        # left = right
    np.testing.assert_allclose(np.array(axle) / KIP, [8, 32, 32], rtol=1e-9)
    assert veh.hitch_forces(G)[0] == pytest.approx(hitch, rel=1e-12)


def test_tractor_3s2_static_axle_loads_by_hand():
    """Trailer moment balance about the hitch (supports: hitch, trailer-beam pivot), tractor
    about the steer axle (supports: steer axle, drive-beam pivot), then each walking beam
    about its pivot midway between its axles (equal halves): exact to round-off."""
    data = raw("tractor_3s2")
    d = {b["name"]: b for b in data["body"]}
    grp = {g["name"]: g for g in data["axle_group"]}
    xh = data["hitch"][0]["x"]
    tr, tc = d["trailer"], d["tractor"]
    xtp, xdp = grp["trailer_beam"]["x"], grp["drive_beam"]["x"]
    r_tb = G * tr["mass"] * (tr["x"] - xh) / (xtp - xh)
    hitch = G * tr["mass"] - r_tb
    r_db = (G * tc["mass"] * tc["x"] + hitch * xh) / xdp
    r_steer = G * tc["mass"] + hitch - r_db
    beam_d, beam_t = G * grp["drive_beam"]["mass"], G * grp["trailer_beam"]["mass"]
    axle = [r_steer + G * d["steer_axle"]["mass"],
            (r_db + beam_d) / 2 + G * d["drive1"]["mass"],
            (r_db + beam_d) / 2 + G * d["drive2"]["mass"],
            (r_tb + beam_t) / 2 + G * d["trailer1"]["mass"],
            (r_tb + beam_t) / 2 + G * d["trailer2"]["mass"]]
    veh = vehicles.load("tractor_3s2")
    p0 = veh.static_wheel_loads(G).reshape(5, 2)
    np.testing.assert_allclose(p0.sum(axis=1), axle, rtol=1e-12)
    np.testing.assert_allclose(p0[:, 0], p0[:, 1], rtol=1e-12)
    groups = np.array([axle[0], axle[1] + axle[2], axle[3] + axle[4]]) / KIP
    np.testing.assert_allclose(groups, [12, 34, 34], rtol=1e-9)
    assert veh.hitch_forces(G)[0] == pytest.approx(hitch, rel=1e-12)


# ---- a small planar tractor-semitrailer written out by hand (Lagrange) --------------------
M1, I1, M2, I2, MF, MR, MT = 6000.0, 2.0e4, 20000.0, 1.5e5, 500.0, 900.0, 800.0
X1, XH, X2, XR, XT = -1.8, -3.6, -8.0, -3.8, -12.0
KF, KR, KT_S, KTF, KTR, KTT = 3.0e5, 9.0e5, 8.0e5, 1.5e6, 3.0e6, 2.5e6


def small_spec(kp: float | None = None) -> VehicleSpec:
    bodies = (BodySpec("tractor", M1, X1, pitch_inertia=I1),
              BodySpec("trailer", M2, X2, pitch_inertia=I2),
              BodySpec("fa", MF, 0.0), BodySpec("ra", MR, XR), BodySpec("ta", MT, XT))
    springs = [SpringSpec("tractor", "fa", 0.0, 0.0, KF), SpringSpec("tractor", "ra", XR, 0.0, KR),
               SpringSpec("trailer", "ta", XT, 0.0, KT_S)]
    hitches = ()
    if kp is None:
        hitches = (HitchSpec("tractor", "trailer", XH),)
    else:
        springs.append(SpringSpec("tractor", "trailer", XH, 0.0, kp))
    wheels = (WheelSpec("fa", 0.0, 0.0, KTF), WheelSpec("ra", XR, 0.0, KTR),
              WheelSpec("ta", XT, 0.0, KTT))
    return VehicleSpec("small semi", bodies, tuple(springs), wheels, hitches=hitches)


def test_small_semitrailer_vs_lagrange_by_hand():
    """Coordinates z1, th1 (tractor bounce/pitch), th2 (trailer pitch), zf, zr, zt. The
    trailer CoM is at z2 = z1 + (XH - X1) th1 + (X2 - XH) th2 (the hitch point moves with
    the tractor), so T = 1/2 M1 z1'^2 + 1/2 I1 th1'^2 + 1/2 M2 z2'^2 + 1/2 I2 th2'^2 + axles;
    V from the three suspensions and three tyres. Same numbers, same eigen solver:
    round-off only."""
    a = np.array([1.0, XH - X1, X2 - XH, 0, 0, 0])      # z2 in the coordinates
    M = np.diag([M1, I1, I2, MF, MR, MT]) + M2 * np.outer(a, a)
    e = np.eye(6)
    u_tr = lambda x: e[0] + (x - X1) * e[1]                          # noqa: E731
    u_tl = lambda x: a + (x - X2) * e[2]                             # noqa: E731
    K = (KF * np.outer(u_tr(0.0) - e[3], u_tr(0.0) - e[3])
         + KR * np.outer(u_tr(XR) - e[4], u_tr(XR) - e[4])
         + KT_S * np.outer(u_tl(XT) - e[5], u_tl(XT) - e[5])
         + np.diag([0, 0, 0, KTF, KTR, KTT]))
    f_ref = np.sqrt(sla.eigh(K, M, eigvals_only=True)) / (2 * math.pi)
    veh = vehicles.build(small_spec())
    assert veh.dof_names == ("tractor.bounce", "tractor.pitch", "trailer.pitch", "fa.bounce",
                             "ra.bounce", "ta.bounce")
    np.testing.assert_allclose(veh.M, M, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(veh.eigenfrequencies(), f_ref, rtol=1e-10)
    # gravity load: the trailer weight acts on z2 -> M2 * a
    np.testing.assert_allclose(veh.gravity_load, [M1 + M2, M2 * (XH - X1), M2 * (X2 - XH),
                                                  MF, MR, MT], rtol=1e-12)
    # the trailer bounce follows the hitch: q_full = T q
    qf = veh.constraint_map @ np.arange(1.0, 7.0)
    i = veh.full_dof_names.index("trailer.bounce")
    assert qf[i] == pytest.approx(1.0 + 2.0 * (XH - X1) + 3.0 * (X2 - XH), rel=1e-12)


def test_small_semitrailer_penalty_spring_converges_to_the_hitch():
    """A hitch is the limit of a stiff vertical spring: the penalty frequencies approach
    the constrained ones from below with error O(1/kp) (x10 kp -> ~/10 error)."""
    f = vehicles.build(small_spec()).eigenfrequencies()
    err = []
    for kp in (1e9, 1e10):
        fp = vehicles.build(small_spec(kp)).eigenfrequencies()[:6]
        assert np.all(fp <= f * (1 + 1e-12))
        err.append(np.max(np.abs(fp / f - 1)))
    assert err[0] < 1e-3
    assert err[1] == pytest.approx(err[0] / 10, rel=0.05)


def test_walking_beam_lever_rule_and_tyre_independence():
    """A tandem on a walking beam pivoted at distance a behind axle 1 and b before axle 2
    shares its load by the lever rule b : a, whatever the tyre stiffnesses (statically
    determinate beam)."""
    def truck(x_pivot: float, kt2: float):
        data = {"name": "t", "body": [
            {"name": "body", "mass": 10000.0, "x": -3.0, "pitch_inertia": 3e4},
            {"name": "fa", "mass": 500.0, "x": 0.0},
            {"name": "a1", "mass": 800.0, "x": -4.0}, {"name": "a2", "mass": 800.0, "x": -5.4}],
            "spring": [{"a": "body", "b": "fa", "x": 0.0, "k": 4e5}],
            "axle_group": [{"name": "beam", "body": "body", "axles": ["a1", "a2"],
                            "x": x_pivot, "k": 1.5e6, "mass": 200.0, "pitch_inertia": 40.0}],
            "wheel": [{"body": "fa", "kt": 1.5e6}, {"body": "a1", "x": -4.0, "kt": 3e6},
                      {"body": "a2", "x": -5.4, "kt": kt2}]}
        return vehicles.from_dict(data)

    for xp, kt2 in ((-4.7, 3e6), (-4.7, 1e6), (-4.5, 2e6)):
        veh = truck(xp, kt2)
        p0 = veh.static_wheel_loads(G)
        group = p0[1] + p0[2] - 2 * 800.0 * G            # beam pivot load + beam weight
        a, b = xp - (-5.4), -4.0 - xp                     # pivot to axle 2 / axle 1
        assert p0[1] - 800 * G == pytest.approx(group * a / (a + b), rel=1e-11)
        assert p0[2] - 800 * G == pytest.approx(group * b / (a + b), rel=1e-11)


# EN 1991-2 Table 4.7 (FLM4): axle spacings (m) and equivalent axle loads (kN)
FLM4 = {1: ([4.5], [70, 130]), 2: ([4.2, 1.3], [70, 120, 120]),
        3: ([3.2, 5.2, 1.3, 1.3], [70, 150, 90, 90, 90]), 4: ([3.4, 6.0, 1.8], [70, 140, 90, 90]),
        5: ([4.8, 3.6, 4.4, 1.3], [70, 130, 90, 80, 80])}


@pytest.mark.parametrize("n", sorted(FLM4))
def test_flm4_lorries_geometry_and_axle_loads(n):
    """The code's numbers: axle positions and static axle loads (tandems and tridems on
    walking beams share equally, left = right) exactly; wheel centres 2.0 m apart."""
    spacing, loads = FLM4[n]
    veh = vehicles.load(f"flm4_lorry{n}")
    p0 = veh.static_wheel_loads(G).reshape(-1, 2)
    np.testing.assert_allclose(p0.sum(axis=1), np.array(loads) * 1e3, rtol=1e-11)
    np.testing.assert_allclose(p0[:, 0], p0[:, 1], rtol=1e-11)
    np.testing.assert_allclose(veh.wheel_x[::2], -np.concatenate([[0], np.cumsum(spacing)]),
                               atol=1e-12)
    np.testing.assert_allclose(veh.wheel_y, np.tile([1.0, -1.0], len(loads)))


def test_rear_spacing_keeps_the_axle_loads():
    for v in (4.27, 6.0, 9.14):
        veh = vehicles.hs20_44(rear_spacing=v)
        p0 = veh.static_wheel_loads(G).reshape(3, 2).sum(axis=1) / KIP
        np.testing.assert_allclose(p0, [8, 32, 32], rtol=1e-9)
        assert veh.length == pytest.approx(4.27 + v, rel=1e-12)
    for bad in (4.0, 9.5):
        with pytest.raises(ValueError, match="rear_spacing"):
            vehicles.hs20_44(rear_spacing=bad)


def test_planar_reduction_of_the_articulated_trucks():
    """Laterally symmetric vehicles: the pitch-plane model's modes are the 3D model's
    bounce/pitch modes; its static axle loads are the 3D axle loads."""
    for name in ("hs20_44", "tractor_3s2"):
        veh = vehicles.load(name)
        pl = veh.planar()
        f3 = veh.eigenfrequencies()
        for f in pl.eigenfrequencies():
            assert np.min(np.abs(f3 - f)) < 1e-9 * f
        np.testing.assert_allclose(pl.static_wheel_loads(), veh.static_wheel_loads()
                                   .reshape(-1, 2).sum(axis=1), rtol=1e-11)


def base_data() -> dict:
    return raw("tractor_3s2")


@pytest.mark.parametrize("edit, match", [
    (lambda d: d["hitch"][0].update(b="semi"), r"hitch\[0\]: key 'b' names unknown body 'semi'"),
    (lambda d: d["hitch"][0].update(a="cab"), r"hitch\[0\]: key 'a' names unknown body 'cab'"),
    (lambda d: d["hitch"][0].update(a="trailer"), r"hitch\[0\]: keys 'a' and 'b'"),
    (lambda d: d["hitch"][0].update(roll="yes"), r"hitch\[0\]: key 'roll'"),
    (lambda d: d["axle_group"][0].update(axles=[]), r"axle_group\[0\]: key 'axles'"),
    (lambda d: d["axle_group"][0].update(axles=["drive1"]), r"axle_group\[0\]: key 'axles'"),
    (lambda d: d["axle_group"][1].update(axles=["trailer1", "t9"]),
     r"axle_group\[1\]: key 'axles' names unknown body 't9'"),
    (lambda d: d["axle_group"][0].pop("roll_inertia"), r"axle_group\[0\]: key 'roll_inertia'"),
    (lambda d: d["axle_group"][0].pop("k"), r"axle_group\[0\]: missing key 'k'"),
    (lambda d: d["hitch"].append({"a": "steer_axle", "b": "trailer", "x": 0.0}),
     r"hitch\[1\]: body 'trailer' \(key 'b'\) is already"),
])
def test_bad_articulation_input(edit, match):
    d = base_data()
    edit(d)
    with pytest.raises(ValueError, match=match):
        vehicles.from_dict(d, "bad.toml")


def test_hitch_loop_and_roll_mismatch():
    b = (BodySpec("a", 1000.0, 0.0, pitch_inertia=1e3), BodySpec("b", 1000.0, -2.0,
                                                                   pitch_inertia=1e3))
    w = (WheelSpec("a", 0.0, 0.0, 1e6), WheelSpec("b", -4.0, 0.0, 1e6))
    loop = (HitchSpec("a", "b", -1.0), HitchSpec("b", "a", -1.0))
    with pytest.raises(ValueError, match="loop"):
        vehicles.build(VehicleSpec("loop", b, (), w, hitches=loop))
    b2 = (b[0], BodySpec("b", 1000.0, -2.0, pitch_inertia=1e3, roll_inertia=1e3))
    with pytest.raises(ValueError, match="key 'roll'"):
        vehicles.build(VehicleSpec("roll", b2, (), w, hitches=(HitchSpec("a", "b", -1.0),)))


def test_moving_force_wheels_need_no_bodies():
    d = raw("hl93_truck")
    d["body"] = [{"name": "x", "mass": 1.0}]
    with pytest.raises(ValueError, match="key 'force'"):
        vehicles.from_dict(d, "bad.toml")
    veh = vehicles.load("hl93_tandem")
    assert veh.is_force and veh.n_wheels == 4 and veh.length == pytest.approx(1.2)


def test_dual_tyres_of_the_3s2_share_the_wheel_load():
    """Dual tyres (two contact points per side at their lateral spacing): each tyre of a
    dual wheel pair carries the single-wheel model's load (each tyre has half the wheel's
    kt; the pair's vertical stiffness is the wheel's, its roll stiffness differs by
    O((s/2)^2 / y^2), so the split is not exactly equal: the pair sum is checked to the
    1e-9 of round-off on the statically determinate vehicle)."""
    single = vehicles.load("tractor_3s2")
    dual = vehicles.load("tractor_3s2", dual_tyres=True)
    assert dual.n_wheels == 2 + 8 * 2
    p1, p2 = single.static_wheel_loads(G), dual.static_wheel_loads(G)
    np.testing.assert_allclose(p2[:2], p1[:2], rtol=1e-9)
    pair = p2[2:].reshape(-1, 2).sum(axis=1)
    np.testing.assert_allclose(pair, p1[2:], rtol=1e-9)
    assert abs(dual.wheel_y[2] - dual.wheel_y[3]) == pytest.approx(0.3048)


# ---- articulated vehicles through the coupled solver ---------------------------------------
def smooth_beam():
    import vbi_backends as vbi
    return vbi.bridges.beam(spans=[40.0], EI=8.0e10, mass_per_length=2.0e4, n_elements=40,
                            damping=0.02)


def test_reduced_hitch_vs_penalty_hitch_through_the_solver():
    """The reduced-coordinate vehicle (non-diagonal M) crossing a beam against the same
    vehicle in full coordinates (diagonal M) with the hitch as a stiff spring kp: the
    midspan history converges to it as O(1/kp) (measured 6.1e-6 at 1e9, 6.1e-7 at 1e10
    N/m); dt resolves the penalty mode (10 steps per period at 1e10 N/m)."""
    import vbi_backends as vbi
    from vbi_backends.backends import simulate

    br = smooth_beam()
    runs = [simulate(vbi.Scenario(bridge=br, vehicle=vehicles.build(small_spec(kp)),
                                  speed=25.0, dt=2.5e-4), backend="planar")
            for kp in (None, 1e9, 1e10)]
    ref = runs[0].displacement[:, 0]
    err = [np.max(np.abs(r.displacement[:, 0] - ref)) / np.max(np.abs(ref)) for r in runs[1:]]
    assert err[0] < 2e-5
    assert err[1] == pytest.approx(err[0] / 10, rel=0.1)


@pytest.mark.parametrize("name", ["tractor_3s2", "hs20_44"])
def test_articulated_3d_on_a_smooth_beam_vs_planar_reduction(name):
    """3D articulated truck (coupled-fem, both wheel lines on the beam) vs the planar
    backend on its pitch-plane reduction: a laterally symmetric vehicle on a beam excites
    no roll, so the two are the same equations (required: DAF within 1 %; measured
    agreement ~1e-12, round-off)."""
    import vbi_backends as vbi
    from vbi_backends.backends import simulate

    sc = vbi.Scenario(bridge=smooth_beam(), vehicle=vehicles.load(name), speed=25.0, dt=2e-3)
    r3 = simulate(sc, backend="coupled-fem", penalty=None)
    r2 = simulate(sc, backend="planar")
    assert r3.daf() == pytest.approx(r2.daf(), rel=1e-8)
    assert r3.daf() > 1.0
    np.testing.assert_allclose(r3.displacement[:, 0], r2.displacement[:, 0], rtol=0,
                               atol=1e-9 * np.max(np.abs(r2.displacement[:, 0])))


def test_vertical_reduction_per_axle():
    """Articulated vehicles and walking beams: one quarter car per axle with the exact 3D
    axle loads and the total mass; the per-axle rule gives the body-split rule's model for
    a vehicle without hitches (the H20-44: same frequencies); walking-beam axles take half
    the group's spring and beam each (tandem pivoted midway)."""
    from vbi_backends.vehicles.model import _vertical_by_axle

    h = vehicles.h20_44()
    np.testing.assert_allclose(_vertical_by_axle(h.planar(), "h", G).eigenfrequencies(),
                               h.vertical().eigenfrequencies(), rtol=1e-12)
    for name in ("hs20_44", "tractor_3s2", "flm4_lorry3", "flm4_lorry5"):
        veh = vehicles.load(name)
        vert = veh.vertical()
        assert all(n.endswith(".bounce") for n in vert.dof_names)
        assert vert.mass == pytest.approx(veh.mass, rel=1e-12)
        np.testing.assert_allclose(vert.static_wheel_loads(G),
                                   veh.static_wheel_loads(G).reshape(-1, 2).sum(axis=1),
                                   rtol=1e-10)
    vert = vehicles.load("tractor_3s2").vertical()
    k = {s.b: s.k for s in vert.spec.springs}
    m = {b.name: b.mass for b in vert.spec.bodies}
    assert k["drive1"] == pytest.approx(1.0e6, rel=1e-12)      # 2 sides x 1e6 / 2 axles
    assert m["drive1"] == pytest.approx(1100.0 + 150.0, rel=1e-12)


def test_articulated_truck_runs_on_the_vertical_backend():
    import vbi_backends as vbi
    from vbi_backends.backends import simulate

    sc = vbi.Scenario(bridge=smooth_beam(), vehicle=vehicles.load("tractor_3s2"), speed=25.0,
                      dt=2e-3)
    rv, rp = simulate(sc, backend="vertical"), simulate(sc, backend="planar")
    # different vehicle models, same static loads: the deflections agree to the dynamic
    # part (a few % of the static peak on a smooth road)
    assert rv.daf() == pytest.approx(rp.daf(), rel=0.05)


def test_articulated_vehicles_reach_both_front_doors_and_contact_masses():
    from vbi_backends import builders
    from vbi_backends.backends.coupled_fem import with_contact_masses

    # the parametrised HS20-44 is a vehicle type of scenario and study files
    v = builders.build_vehicle({"type": "hs20_44", "rear_spacing": 6.0})
    ref = vehicles.hs20_44(rear_spacing=6.0)
    np.testing.assert_allclose(v.static_wheel_loads(), ref.static_wheel_loads(), rtol=1e-12)
    # the contact-mass model keeps the fifth wheel: the statics are unchanged (the small
    # contact bodies only add their own weight, here 0)
    semi = vehicles.load("tractor_3s2")
    cm = with_contact_masses(semi, 1e-6, 1e9)
    assert cm.n_wheels == semi.n_wheels
    np.testing.assert_allclose(cm.static_wheel_loads(), semi.static_wheel_loads(),
                               rtol=1e-6)
