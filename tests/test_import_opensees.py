"""vbi.bridges.from_opensees: a live openseespy model imported as a Bridge.

References are OpenSees itself: its dense assembled system (``printA`` of a ``FullGeneral``
system with the ``GimmeMCK`` integrator), its static solution with ``eleResponse`` /
``nodeReaction``, and its own Newmark transient under the same moving nodal loads.
"""

from __future__ import annotations

import numpy as np
import pytest

# openseespy raises RuntimeError (not ImportError) when Debian's libblas3 is missing
try:
    import openseespy.opensees as ops
except (ImportError, RuntimeError) as _exc:
    pytest.skip(f"openseespy cannot be imported here: {_exc}", allow_module_level=True)

from validation.cases_fem import build_opensees_girder, build_opensees_slab
from vbi_backends.bridges import deck as deckmod
from vbi_backends.bridges import frame, presets
from vbi_backends.bridges.opensees import from_opensees

SEED = 20251222


def _on_deck(tag, x, y, z):
    return abs(z) < 1e-9 and tag < 1_000_000


def _girder(mesh=(20, 8)):
    return deckmod.girder_deck(
        spans=[25.0], width=9.6, n_girders=4, girder=presets.AASHTO_TYPE_IV,
        deck_thickness=0.22, girder_offset=(54 - 24.73) * presets.IN + 0.11, E=3.0e10,
        nu=0.2, density=2500.0, mesh=mesh, mass="lumped", drilling="hughes-brezzi-2x2",
        rotary_inertia=False,
        diaphragm=frame.FrameSection.rectangle(0.3, 1.2, E=3.0e10, density=2500.0))


def _assembled(m: float, c: float, k: float) -> np.ndarray:
    """OpenSees' own assembled ``m M + c C + k K`` (dense, FullGeneral; small models)."""
    ops.wipeAnalysis()
    ops.constraints("Transformation")
    ops.numberer("Plain")
    ops.system("FullGeneral")
    ops.algorithm("Linear")
    ops.integrator("GimmeMCK", m, c, k)
    ops.analysis("Transient")
    ops.analyze(1, 0.0)        # assembles; the solve of the singular m M fails harmlessly
    n = ops.systemSize()
    a = np.array(ops.printA("-ret")).reshape(n, n)
    ops.wipeAnalysis()
    return a


def _equations(br) -> np.ndarray:
    ops.wipeAnalysis()
    ops.constraints("Transformation")
    ops.numberer("Plain")
    ops.system("UmfPack")
    ops.algorithm("Linear")
    ops.integrator("LoadControl", 1.0)
    ops.analysis("Static")
    assert ops.analyze(1) == 0        # numbers the equations (no load: u stays 0)
    return np.array([ops.nodeDOFs(int(t))[d - 1] for t, d in br.free_dofs])


def _rel_fro(a, b) -> float:
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


@pytest.fixture(scope="module")
def girder():
    build_opensees_girder(ops, _girder())
    ops.rayleigh(0.31, 2.0e-4, 0.0, 0.0)
    br = from_opensees(_on_deck, name="girder deck (OpenSees)")
    return br


def test_girder_deck_matrices_equal_opensees_assembled(girder):
    # same element matrices summed in another order: round-off, n eps ~ 1e-14; 1e-12
    br = girder
    eq = _equations(br)
    assert np.unique(eq).size == br.n_dof and eq.min() == 0
    ix = np.ix_(eq, eq)
    ko, mo = _assembled(0, 0, 1)[ix], _assembled(1, 0, 0)[ix]
    co = _assembled(0, 1, 0)[ix]
    assert _rel_fro(br.K.toarray(), ko) < 1e-12
    assert _rel_fro(br.M.toarray(), mo) < 1e-12
    assert _rel_fro(br.C.toarray(), co) < 1e-12
    # the damping read is the domain's Rayleigh damping
    assert _rel_fro(br.C.toarray(), 0.31 * mo + 2.0e-4 * ko) < 1e-12
    assert br.dimension == 2 and (br.x_start, br.x_end) == (0.0, 25.0)
    assert br.cells.shape == (20 * 8, 4)


def _static_loads(br, rng):
    """Random downward nodal loads on the free deck nodes, applied in OpenSees; returns
    the imported load vector."""
    ops.timeSeries("Constant", 77)
    ops.pattern("Plain", 77, 77)
    f = np.zeros(br.n_dof)
    rows = br.dof_map
    for i in br.deck_nodes[::3]:
        row = rows[6 * i + 2]
        if row.nnz == 0:
            continue
        p = -1e5 * rng.random()
        ops.load(int(br.node_tags[i]), 0.0, 0.0, p, 0.0, 0.0, 0.0)
        f += p * row.toarray().ravel()
    return f


def test_element_forces_and_reactions_equal_opensees_static(girder):
    # OpenSees' own static solution and element recovery vs our rows @ K^-1 f: the same
    # linear algebra in two codes, round-off of a condition number ~1e8: 1e-8 of the peak
    import scipy.sparse.linalg as spla

    br = girder
    rng = np.random.default_rng(SEED)
    _equations(br)
    f = _static_loads(br, rng)
    assert ops.analyze(1) == 0
    ops.reactions()
    u = spla.spsolve(br.K.tocsc(), f)
    beams = [t for t, ty in zip(br.element_tags, br.element_types) if ty == "ElasticBeam3d"]
    assert len(beams) == 4 * 20 + 2 * 6      # girders + diaphragms (6 cells, 2 supports)
    ours = np.array([br.element_force_rows(t)[0] @ u for t in beams])
    theirs = np.array([ops.eleResponse(int(t), "localForce") for t in beams])
    assert np.max(np.abs(ours - theirs)) < 1e-8 * np.max(np.abs(theirs))
    kr, _, _ = br.reaction_rows()
    r_ours = kr @ u
    # OpenSees reports the rigid links' constraint forces at the linked (girder) nodes: a
    # support's vertical reaction is its own plus those of the nodes linked to it (a rigid
    # beam link passes a vertical force unchanged)
    linked = {}
    for c in ops.getConstrainedNodes():
        for r in ops.getRetainedNodes(c):
            linked.setdefault(int(r), []).append(int(c))
    vert = br.reaction_dofs[:, 1] == 3
    r_ops = np.array([ops.nodeReaction(int(t), 3)
                      + sum(ops.nodeReaction(c, 3) for c in linked.get(int(t), []))
                      for t in br.reaction_dofs[vert, 0]])
    assert np.max(np.abs(r_ours[vert] - r_ops)) < 1e-8 * np.max(np.abs(r_ops))
    # vertical equilibrium: the bearings carry the applied load
    assert abs(r_ours[vert].sum() + f.sum()) < 1e-8 * abs(f.sum())
    ops.remove("loadPattern", 77)
    ops.wipeAnalysis()


def _force_vehicle(loads, x, y):
    from vbi_backends.vehicles import VehicleSpec, WheelSpec, build

    wheels = tuple(WheelSpec("", float(a), float(b), np.inf, 0.0) for a, b in zip(x, y))
    return build(VehicleSpec(name="forces", bodies=(), springs=(), wheels=wheels,
                             forces=tuple(float(p) for p in loads)))


@pytest.mark.slow
def test_moving_force_crossing_reproduces_opensees_transient():
    # the same matrices, loads and Newmark average acceleration: the two histories differ
    # by the solvers' round-off (~1e-12) and OpenSees' load evaluation; 0.01 % of the
    # peak and 0.05 % on the history are the figures
    import vbi_backends as vbi

    br = deckmod.slab(20.0, 6.0, 0.8, mesh=(20, 6), mass="lumped", damping=0.02)
    build_opensees_slab(ops, br)
    ops.rayleigh(*br.rayleigh, 0.0, 0.0)
    imp = from_opensees(lambda t, x, y, z: True, name="slab (OpenSees)")
    veh = _force_vehicle([7.0e4, 7.0e4, 3.0e4, 3.0e4], [0.0, 0.0, -4.3, -4.3],
                         [-0.9, 0.9, -0.9, 0.9])
    sc = vbi.Scenario(bridge=imp, vehicle=veh, speed=25.0, dt=2e-3, lane_offset=0.7,
                      approach=5.0, extra_time=0.1)
    r = vbi.simulate(sc, backend="coupled-fem")
    w_ops = _opensees_transient(imp, sc, r)
    w = r.displacement[:, 0]
    peak = w_ops.min() / w.min() - 1
    hist = np.max(np.abs(w_ops - w)) / np.max(np.abs(w))
    print(f"peak difference {peak:.2e}, history {hist:.2e}")
    assert abs(peak) < 1e-4
    assert np.max(np.abs(w_ops - w)) < 5e-4 * np.max(np.abs(w))


def _opensees_transient(br, sc, r) -> np.ndarray:
    """OpenSees Newmark transient under the wheel loads as nodal loads (the imported deck's
    shape-function weights); returns the deflection at the first output point."""
    xb = sc.to_bridge_x(r.wheel_x)
    ops.wipeAnalysis()
    ops.timeSeries("Constant", 5)
    ops.constraints("Plain")
    ops.numberer("RCM")
    ops.system("UmfPack")
    ops.algorithm("Linear")
    ops.integrator("Newmark", 0.5, 0.25)
    ops.analysis("Transient")
    oi, ow = br.deck_weights(r.output_x[:1], r.output_y[:1])
    w = np.zeros(r.t.size)
    for n in range(1, r.t.size):
        ops.pattern("Plain", 5, 5)
        on = r.on_deck[n]
        idx, wt = br.deck_weights(xb[n, on], r.wheel_y[on])
        for k, p in enumerate(r.static_wheel_load[on]):
            for a in range(4):
                if idx[k, a] >= 0 and wt[k, a] != 0:
                    ops.load(int(br.node_tags[idx[k, a]]), 0.0, 0.0, -p * wt[k, a], 0, 0, 0)
        ops.analyze(1, r.dt)
        ops.remove("loadPattern", 5)
        w[n] = sum(ow[0, a] * ops.nodeDisp(int(br.node_tags[oi[0, a]]), 3)
                   for a in range(4) if oi[0, a] >= 0)
    ops.wipeAnalysis()
    return w


def test_crossing_element_forces_coupled_fem_replay_and_modal(girder):
    # coupled-fem: the recovered girder forces equal OpenSees' eleResponse of the same
    # displacements replayed with setNodeDisp (two codes, one linear map: 1e-8 of the peak);
    # modal (20 modes + static correction) vs coupled-fem: 2 % of the peak, the modal
    # backend's documented accuracy on girder moments (docs/fem.md)
    import vbi_backends as vbi

    br = girder
    sc = vbi.Scenario(bridge=br, vehicle=vbi.vehicles.h20_44(), speed=20.0, lane_offset=1.8,
                      approach=10.0)
    rf = vbi.simulate(sc, backend="coupled-fem", store_dofs=True)
    rm = vbi.simulate(sc, backend="modal")
    beams = [t for t, ty in zip(br.element_tags, br.element_types) if ty == "ElasticBeam3d"]
    mid = beams[2 * 20 + 9]               # girder 2 (under the lane), element at x ~ 12 m
    f = rf.element_forces(mid)
    fm = rm.element_forces(mid, scenario=sc)
    assert f.shape == (rf.t.size, 12)
    peak = np.max(np.abs(f), axis=0)
    assert peak[0] > 1e5 and peak[4] > 1e4      # composite action: axial force, bending
    assert np.all(np.max(np.abs(fm - f), axis=0) < 0.02 * peak.max())
    assert np.max(np.abs(fm[:, 4] - f[:, 4])) < 0.02 * peak[4]
    ops.wipeAnalysis()
    for n in np.linspace(0, rf.t.size - 1, 5).astype(int)[1:-1]:
        ufull = br.dof_map @ rf.dof_history[n]
        for i, t in enumerate(br.node_tags):
            for d in range(6):
                ops.setNodeDisp(int(t), d + 1, float(ufull[6 * i + d]), "-commit")
        ops.eleForce(int(mid))      # the element's state from the set displacements
        theirs = np.array(ops.eleResponse(int(mid), "localForce"))
        assert np.max(np.abs(f[n] - theirs)) < 1e-8 * np.max(np.abs(theirs))
    for t in br.node_tags:
        for d in range(6):
            ops.setNodeDisp(int(t), d + 1, 0.0, "-commit")
    # bearing reactions: the live load (and, at rest, nothing else) on the supports
    r = rf.support_reactions(sc)
    vert = br.reaction_dofs[:, 1] == 3
    total = r[:, vert].sum(axis=1)
    on = rf.on_deck.all(axis=1)
    w = rf.static_wheel_load.sum()
    # the deck's vertical inertia force oscillates about zero: the mean over the crossing is
    # the truck's weight (the crossing's 2 % fluctuation of the mean), peaks within 15 %
    print("reaction mean / W", total[on].mean() / w, np.max(np.abs(total[on] / w - 1)))
    assert abs(total[on].mean() / w - 1) < 0.02
    assert np.all(np.abs(total[on] - w) < 0.15 * w)


def _beam_model(ops_, n=4, density=78.5, element="elasticBeamColumn"):
    ops_.wipe()
    ops_.model("basic", "-ndm", 3, "-ndf", 6)
    for i in range(n + 1):
        ops_.node(i + 1, 2.0 * i, 0.0, 0.0)
    ops_.fix(1, 1, 1, 1, 1, 0, 0)
    ops_.fix(n + 1, 0, 1, 1, 0, 0, 0)
    ops_.geomTransf("Linear", 1, 0.0, 0.0, 1.0)
    ops_.section("Elastic", 1, 2e11, 0.01, 1e-5, 1e-5, 8e10, 1e-5)
    ops_.beamIntegration("Legendre", 1, 1, 3)
    for i in range(n):
        if element == "elasticBeamColumn":
            ops_.element(element, i + 1, i + 1, i + 2, 0.01, 2e11, 8e10, 1e-5, 1e-5, 1e-5, 1,
                         "-mass", density)
        else:
            ops_.element(element, i + 1, i + 1, i + 2, 1, 1)


def test_beam_line_deck_is_one_dimensional():
    _beam_model(ops)
    br = from_opensees(range(1, 6))
    assert br.dimension == 1 and br.length == 8.0
    row = br.deck_interpolation(np.array([3.0]), np.array([0.0]))
    assert row.nnz == 2 and abs(row.sum() - 1.0) < 1e-15      # linear between two nodes


@pytest.mark.parametrize("build, deck, match", [
    (lambda: _beam_model(ops, element="dispBeamColumn"), range(1, 6), "not supported"),
    (lambda: _beam_model(ops, density=0.0), range(1, 6), "no mass"),
    (lambda: _beam_model(ops), range(100, 200), "deck selection gives 0 node"),
    (lambda: (_beam_model(ops), ops.node(99, 1.0, 5.0, 0.0)), range(1, 6), "singular"),
    (lambda: _beam_model(ops), [1, 2, 77], "not in the model"),
])
def test_bad_models_are_refused_with_one_line(build, deck, match):
    build()
    with pytest.raises(ValueError, match=match):
        from_opensees(deck)


SCRIPT = '''
import openseespy.opensees as ops
ops.model("basic", "-ndm", 3, "-ndf", 6)
nx, ny, L, W = 12, 4, 12.0, 4.0
for j in range(ny + 1):
    for i in range(nx + 1):
        ops.node(1 + j * (nx + 1) + i, L * i / nx, -W / 2 + W * j / ny, 0.0)
        if i in (0, nx):
            ops.fix(1 + j * (nx + 1) + i, 1, 1, 1, 1, 0, 1)
        else:
            ops.fix(1 + j * (nx + 1) + i, 1, 1, 0, 0, 0, 1)
ops.section("ElasticMembranePlateSection", 1, 3.0e10, 0.2, 0.6, 2500.0)
e = 1
for j in range(ny):
    for i in range(nx):
        n1 = 1 + j * (nx + 1) + i
        ops.element("ShellMITC4", e, n1, n1 + 1, n1 + nx + 2, n1 + nx + 1, 1)
        e += 1
'''

RUN = '''
backend = "coupled-fem"
[bridge]
type = "opensees"
script = "deck.py"
deck_z = 0.0
damping = 0.02
[vehicle]
type = "moving_force"
P = 1.0e5
speed = 20.0
'''


def test_vbi_run_with_an_opensees_script(tmp_path, capsys):
    import json

    from vbi_backends.cli import main

    (tmp_path / "deck.py").write_text(SCRIPT)
    (tmp_path / "sc.toml").write_text(RUN)
    out = tmp_path / "r.npz"
    assert main(["run", str(tmp_path / "sc.toml"), "-o", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out)
    # a 100 kN force at midspan of a 12 m x 4 m x 0.6 m slab strip: w = P L^3 / (48 EI)
    ei = 3.0e10 * 4.0 * 0.6**3 / 12
    w_beam = 1.0e5 * 12.0**3 / (48 * ei)
    assert 0.9 * w_beam < summary["max_deflection"] < 1.3 * w_beam   # + plate action, DAF
    (tmp_path / "deck.py").write_text("raise RuntimeError('broken model')\n")
    assert main(["run", str(tmp_path / "sc.toml"), "-o", str(tmp_path / "s.npz")]) == 2
    err = capsys.readouterr().err
    assert "deck.py" in err and "broken model" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "s.npz").exists()


def _small_grillage(og):
    # SI units throughout (ospgrillage's codified materials give E in MPa)
    concrete = og.create_material(E=3.48e10, G=1.45e10, v=0.2, rho=2400.0)
    main = og.create_member(section=og.create_section(A=0.896, J=0.133, Iy=0.213, Iz=0.259,
                                                      Ay=0.233, Az=0.58), material=concrete)
    edge = og.create_member(section=og.create_section(A=0.0446, J=2.28e-3, Iy=0.223,
                                                      Iz=1.2e-3, Ay=0.0372, Az=0.0372),
                            material=concrete)
    slab = og.create_member(section=og.create_section(A=0.04428, J=2.6e-4, Iy=1.1e-4,
                                                      Iz=0.242, Ay=0.369, Az=0.369,
                                                      unit_width=True), material=concrete)
    g = og.create_grillage(bridge_name="small", long_dim=16.0, width=7.0, skew=0,
                           num_long_grid=7, num_trans_grid=17, edge_beam_dist=1.0,
                           mesh_type="Ortho")
    for member, m in (("edge_beam", edge), ("exterior_main_beam_1", main),
                      ("interior_main_beam", main), ("exterior_main_beam_2", main),
                      ("start_edge", edge), ("end_edge", edge), ("transverse_slab", slab)):
        g.set_member(m, member=member)
    return g


@pytest.mark.slow
def test_h20_44_on_an_ospgrillage_grillage_coupled_fem_and_modal(tmp_path, monkeypatch):
    # the same grillage on both backends: modal (60 modes + static correction) within 2 %
    # of coupled-fem on the midspan deflection (docs/fem.md accuracy); on the beams' end
    # moments 5 % (measured 3.5 %, 4.6 % with 20 modes: the wheel loads jump between the
    # grillage's plan triangles and excite local modes the static correction cannot hold)
    og = pytest.importorskip("ospgrillage")
    import vbi_backends as vbi

    monkeypatch.chdir(tmp_path)                  # ospgrillage writes mat_lib.json here
    from vbi_backends.bridges import from_ospgrillage

    br = from_ospgrillage(_small_grillage(og), damping=0.02)
    assert br.dimension == 2 and br.length == pytest.approx(16.0)
    assert br.y_max - br.y_min == pytest.approx(7.0)
    sc = vbi.Scenario(bridge=br, vehicle=vbi.vehicles.h20_44(), speed=15.0, approach=10.0)
    rf = vbi.simulate(sc, backend="coupled-fem", store_dofs=True)
    rm = vbi.simulate(sc, backend="modal", n_modes=60)
    w, wm = rf.displacement[:, 0], rm.displacement[:, 0]
    assert w.min() < 0 and np.max(np.abs(wm - w)) < 0.02 * np.max(np.abs(w))
    beams = br.force_elements
    # ospgrillage's beams bend about their local z (Mz: components 5 and 11)
    f = np.stack([rf.element_forces(t)[:, [5, 11]] for t in beams], axis=1)
    fm = np.stack([rm.element_forces(t, scenario=sc)[:, [5, 11]] for t in beams], axis=1)
    assert np.max(np.abs(f)) > 1e4
    assert np.max(np.abs(fm - f)) < 0.05 * np.max(np.abs(f))
    # the supports carry the wheel loads: static equilibrium at mid-crossing (round-off)
    import scipy.sparse.linalg as spla

    n = int(np.flatnonzero(rf.on_deck.all(axis=1)).mean())
    xb = sc.to_bridge_x(rf.wheel_x)[n]
    p = rf.contact_force[n]
    us = spla.spsolve(br.K.tocsc(), -(br.deck_interpolation(xb, rf.wheel_y).T @ p))
    vert = br.reaction_dofs[:, 1] == 2                       # uy: ospgrillage's vertical
    total = (br.reaction_rows()[0] @ us)[vert].sum() + (br.direct_load(xb, rf.wheel_y).T @ p
                                                        )[vert].sum()
    assert abs(total / p.sum() - 1) < 1e-9


def test_ospgrillage_npz_export_is_refused_with_a_message(tmp_path):
    from vbi_backends.bridges import from_ospgrillage

    with pytest.raises(ValueError, match=r"export_model \.npz"):
        from_ospgrillage(tmp_path / "model.npz")
    with pytest.raises(ValueError, match="exactly one"):
        from_ospgrillage()


def test_study_fingerprint_covers_the_script(tmp_path):
    from vbi_backends.builders import table_digest

    (tmp_path / "deck.py").write_text(SCRIPT)
    table = {"type": "opensees", "script": "deck.py", "deck_z": 0.0}
    a = table_digest(table, tmp_path)
    assert table_digest(table, tmp_path) == a
    (tmp_path / "deck.py").write_text(SCRIPT.replace("0.6, 2500.0", "0.5, 2500.0"))
    assert table_digest(table, tmp_path) != a


def test_import_after_the_users_own_analysis_is_unchanged():
    # a script that ran an analysis leaves committed displacements and element loads: the
    # probes start from a zeroed committed state and subtract the zero-state forces, so the
    # matrices are those of the fresh model (to round-off of the subtraction)
    _beam_model(ops)
    fresh = from_opensees(range(1, 6))
    _beam_model(ops)
    ops.timeSeries("Constant", 3)
    ops.pattern("Plain", 3, 3)
    ops.load(3, 0.0, 0.0, -5.0e4, 0.0, 0.0, 0.0)
    ops.eleLoad("-ele", 1, 2, "-type", "-beamUniform", 0.0, -1.0e3)   # self weight, N/m
    ops.constraints("Plain")
    ops.numberer("RCM")
    ops.system("UmfPack")
    ops.algorithm("Linear")
    ops.integrator("LoadControl", 1.0)
    ops.analysis("Static")
    assert ops.analyze(1) == 0 and ops.nodeDisp(3, 3) < 0
    after = from_opensees(range(1, 6))          # the user's load pattern stays defined
    assert abs(fresh.K - after.K).max() <= 1e-12 * abs(fresh.K).max()
    assert (fresh.M != after.M).nnz == 0
