"""Verification cases for the bridge finite elements (plates, beams, OpenSees comparison)."""

from __future__ import annotations

import math

import numpy as np

from .harness import Context, NotRun, Outcome, case, md_table, require

# Navier plate used by the plate cases: 10 m x 5 m x 0.1 m concrete, all edges simply supported
A, B, H, E, NU, RHO = 10.0, 5.0, 0.1, 3.0e10, 0.2, 2500.0
D = E * H**3 / (12 * (1 - NU**2))


def _navier_frequencies(k: int) -> list[tuple[float, int, int]]:
    """Lowest ``k`` Kirchhoff plate frequencies (Hz) with their (m, n) half-wave numbers."""
    f = [(math.pi / 2 * ((m / A) ** 2 + (n / B) ** 2) * math.sqrt(D / (RHO * H)), m, n)
         for m in range(1, 12) for n in range(1, 12)]
    return sorted(f)[:k]


def _navier_center_deflection(q: float, terms: int = 199) -> float:
    """Centre deflection (m, downward positive) of the plate under uniform pressure q (Pa)."""
    s = 0.0
    for m in range(1, terms + 1, 2):
        for n in range(1, terms + 1, 2):
            s += (-1) ** ((m + n) // 2 - 1) / (m * n * ((m / A) ** 2 + (n / B) ** 2) ** 2)
    return 16 * q / (math.pi**6 * D) * s


def _plate(mesh: tuple[int, int]):
    slab = require("vbi_backends.bridges.deck", "slab")
    return slab(length=A, width=B, thickness=H, E=E, nu=NU, density=RHO, mesh=mesh,
                supports="edges")


def _two_mesh_figure(ctx: Context, name: str, errors, tol, meshes, ylabel: str) -> str:
    """Relative error per mode on a coarse and a fine mesh with the fine-mesh tolerance
    (log scale); returns the figure's file name."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 3))
    modes = np.arange(1, len(tol) + 1)
    ax.plot(modes, 100 * errors[0], "o-", label=f"mesh {meshes[0]}")
    ax.plot(modes, 100 * errors[1], "s-", label=f"mesh {meshes[1]}")
    ax.plot(modes, 100 * tol, "k--", lw=0.8, label="tolerance (fine mesh)")
    ax.set_yscale("log")
    ax.set_xlabel("mode")
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=7)
    return ctx.savefig(fig, name)


@case("plate-navier", "Bridge finite elements",
      "MITC4 plate: Navier frequencies (6 modes) and static deflection",
      "`bridges.slab(supports='edges')` 10 x 5 x 0.1 m: first 6 frequencies and the centre "
      "deflection under uniform pressure (consistent point loads at element centres)",
      "Navier double series of the Kirchhoff plate")
def plate_navier(ctx: Context) -> Outcome:

    meshes = [(16, 8), (32, 16)] if ctx.quick else [(32, 16), (64, 32)]
    ref = _navier_frequencies(6)
    fr = np.array([r[0] for r in ref])
    q = 1.0e4
    w_ref = _navier_center_deflection(q)
    f_by, w_by = [], []
    for mesh in meshes:
        br = _plate(mesh)
        f_by.append(br.eigen(6)[0])
        xc = 0.5 * (br.x_nodes[:-1] + br.x_nodes[1:])
        yc = 0.5 * (br.y_nodes[:-1] + br.y_nodes[1:])
        area = np.outer(np.diff(br.y_nodes), np.diff(br.x_nodes))
        load = np.zeros(br.n_dof)
        for j, y in enumerate(yc):
            for i, x in enumerate(xc):
                load += br.point_load(x, y, -q * area[j, i])
        u = br.static(load)
        row = br.deck_interpolation(np.array([A / 2]), np.array([0.0]))
        w_by.append(-float((row @ u)[0]))
    e_f = [np.abs(f / fr - 1) for f in f_by]
    e_w = [abs(w / w_ref - 1) for w in w_by]
    # O(h^2) element: the fine-mesh error is ~ 1/3 of the coarse-fine difference
    # (Richardson); allow 1.5x for pre-asymptotic behaviour, plus 1e-3 for the
    # Mindlin - Kirchhoff difference at h / lambda <= 0.02 (shear and rotary inertia)
    tol_f = 1.5 * np.abs(f_by[1] - f_by[0]) / fr / 3 + 1e-3
    tol_w = 1.5 * abs(w_by[1] - w_by[0]) / w_ref / 3 + 1e-3
    ratio = max(float(np.max(e_f[1] / tol_f)), e_w[1] / tol_w)
    rows = [[f"({r[1]},{r[2]})", r[0], f_by[0][k], f_by[1][k], e_f[1][k], tol_f[k]]
            for k, r in enumerate(ref)]
    rows.append(["w centre (m)", w_ref, w_by[0], w_by[1], e_w[1], tol_w])
    fname = _two_mesh_figure(ctx, "plate_navier", e_f, tol_f, meshes, "|f / f_Navier - 1|, %")
    return Outcome(error=ratio, tolerance=1.0,
                   error_label="max over modes and deflection of fine-mesh error / tolerance",
                   tolerance_source="1.5 x Richardson estimate |f_h - f_2h| / 3 of an O(h^2) "
                   "element + 1e-3 Mindlin-Kirchhoff allowance",
                   figure=fname,
                   tables=[md_table(["mode (m,n)", "Navier", f"mesh {meshes[0]}",
                                     f"mesh {meshes[1]}", "rel. error (fine)", "tolerance"],
                                    rows)])


@case("mesh-convergence", "Bridge finite elements", "Mesh convergence orders",
      "observed orders: MITC4 plate f(1,1), f(2,1) (meshes 4x2 ... 32x16, Richardson "
      "self-convergence); Hermite beam "
      "f3 (4 ... 32 elements) vs exact",
      "theory: MITC4 O(h^2); Hermite cubic beam frequency O(h^4) vs "
      "9 pi / (2 L^2) sqrt(EI / m)")
def mesh_convergence(ctx: Context) -> Outcome:
    import matplotlib.pyplot as plt

    beam = require("vbi_backends.bridges", "beam")
    meshes = [(4, 2), (8, 4), (16, 8), (32, 16)]
    h = np.array([A / m[0] for m in meshes])
    fvals: dict[str, list[float]] = {"plate f(1,1)": [], "plate f(2,1)": []}
    for mesh in meshes:
        br = _plate(mesh)
        f = br.eigen(2)[0]
        fvals["plate f(1,1)"].append(f[0])
        fvals["plate f(2,1)"].append(f[1])
    L, EI, m = 25.0, 4.865e10, 18358.0
    nel = np.array([4, 8, 16, 32])
    f3 = 9 * math.pi / (2 * L**2) * math.sqrt(EI / m)
    eb = []
    for n in nel:
        fb = beam(spans=[L], EI=EI, mass_per_length=m, n_elements=int(n)).eigen(3)[0]
        eb.append(abs(fb[2] / f3 - 1))
    rows, worst = [], 0.0
    fig, ax = plt.subplots(figsize=(5.5, 3.4))
    for name, f in fvals.items():
        f = np.array(f)
        # self-convergence (Richardson): the limit of the Mindlin plate differs from the
        # Kirchhoff (Navier) value by O((h/lambda)^2), so use differences between meshes
        dfs = np.abs(np.diff(f))
        p = math.log2(dfs[-2] / dfs[-1])
        rows.append([name, 2.0, p, abs(p - 2.0)])
        worst = max(worst, abs(p - 2.0))
        ax.loglog(h[1:], dfs / f[-1], "o-", label=f"{name}: order {p:.2f}")
    hb = L / nel
    eb = np.array(eb)
    pb = np.polyfit(np.log(hb[:3]), np.log(eb[:3]), 1)[0]
    rows.append(["beam f3 (Hermite, consistent mass)", 4.0, pb, abs(pb - 4.0)])
    worst = max(worst, abs(pb - 4.0))
    ax.loglog(hb, eb, "s-", label=f"beam f3: slope {pb:.2f}")
    ax.set_xlabel("element size, m")
    ax.set_ylabel("relative change / error")
    ax.legend(fontsize=7)
    fname = ctx.savefig(fig, "mesh_convergence")
    return Outcome(error=worst, tolerance=0.2,
                   error_label="max |observed order - theoretical order|",
                   tolerance_source="0.2 on a log-log slope fitted over 3 meshes in the "
                   "asymptotic range (scikit-fem practice uses 0.1 with more meshes); the "
                   "beam's finest mesh is excluded where its error nears round-off",
                   figure=fname,
                   tables=[md_table(["quantity", "theory", "observed", "|difference|"], rows)],
                   notes=["beam errors: " + ", ".join(f"{n} el. {e:.2e}" for n, e in
                                                      zip(nel, eb))])


def _opensees_shell_mesh(ops, br, element: str = "ShellMITC4") -> int:
    """Create the deck mesh of ``br`` in a new OpenSees model: node ``1 + j nx + i`` at
    ``(x_i, y_j, 0)``, ``element`` shells (ShellMITC4 or ShellDKGQ) with an
    ElasticMembranePlateSection (tag 1). Returns the next free element tag."""
    m = br.material
    xg, yg = br.x_nodes, br.y_nodes
    nxn = xg.size
    ops.wipe()
    ops.model("basic", "-ndm", 3, "-ndf", 6)
    for j, y in enumerate(yg):
        for i, x in enumerate(xg):
            ops.node(1 + j * nxn + i, float(x), float(y), 0.0)
    ops.section("ElasticMembranePlateSection", 1, m["E"], m["nu"], m["thickness"],
                m["density"])
    e = 1
    for j in range(yg.size - 1):
        for i in range(nxn - 1):
            n1 = 1 + j * nxn + i
            ops.element(element, e, n1, n1 + 1, n1 + 1 + nxn, n1 + nxn, 1)
            e += 1
    return e


def build_opensees_slab(ops, br) -> None:
    """Build ``br`` (a plate DeckBridge) in OpenSees: node ``1 + j nx + i``, ShellMITC4."""
    _opensees_shell_mesh(ops, br)
    xg, yg = br.x_nodes, br.y_nodes
    nxn = xg.size
    ist = {int(np.argmin(np.abs(xg - s))) for s in br.support_stations}
    for j in range(yg.size):
        for i in range(nxn):
            sup = 1 if i in ist else 0
            ops.fix(1 + j * nxn + i, 1, 1, sup, sup, 0, 1)


def _opensees_slab_frequencies(br, k: int = 6) -> np.ndarray:
    """The same slab in OpenSees: ShellMITC4 + ElasticMembranePlateSection, hard line supports.

    In-plane DOFs (ux, uy) and drilling (rz) are fixed everywhere (a flat plate's bending
    is uncoupled from its membrane), so the model is the Reissner-Mindlin plate; the
    ShellMITC4 mass is lumped translational.
    """
    try:
        import openseespy.opensees as ops
    except Exception as exc:
        raise NotRun(f"openseespy not importable ({type(exc).__name__}: {exc}); "
                     "pip install openseespy (needs libblas3 liblapack3)") from None
    build_opensees_slab(ops, br)
    lam = np.array(ops.eigen(k))
    ops.wipe()
    return np.sqrt(lam) / (2 * math.pi)


def _translational_frequencies(br, k: int = 6) -> np.ndarray:
    """Frequencies of ``br`` with its rotary inertia removed (OpenSees' ShellMITC4 mass)."""
    import scipy.sparse.linalg as spla

    M = br.M.tolil(copy=True)
    nodes = np.arange(br.x_nodes.size * br.y_nodes.size)
    for loc in (1, 2):
        d = br.mesh_dof(nodes, loc)
        for kk in d[d >= 0]:
            M[kk, kk] = 0.0
    lam = spla.eigsh(br.K.tocsc(), k=k, M=M.tocsc(), sigma=0.0, which="LM")[0]
    return np.sqrt(np.sort(lam)) / (2 * math.pi)


@case("opensees-deck", "Bridge finite elements",
      "Continuous slab deck vs OpenSees (first 6 modes)",
      "preset `continuous_slab` (15 + 20 + 15 m, 10 m x 0.85 m) on two meshes, lumped mass",
      "the same mesh in OpenSees (openseespy ShellMITC4, ElasticMembranePlateSection)")
def opensees_deck(ctx: Context) -> Outcome:

    presets = require("vbi_backends.bridges.presets")
    meshes = [(50, 10), (100, 20)] if ctx.quick else [(100, 20), (200, 40)]
    ours, ours_tr, theirs = [], [], []
    for mesh in meshes:
        br = presets.continuous_slab(mesh=mesh, mass="lumped")
        theirs.append(_opensees_slab_frequencies(br))
        ours.append(br.eigen(6)[0])
        ours_tr.append(_translational_frequencies(br))
    d = [np.abs(a / b - 1) for a, b in zip(ours_tr, theirs)]
    # both are O(h^2) MITC4 elements: their difference must shrink >= 3x when h halves
    # (observed order >= log2 3 = 1.58), plus 1e-4 for the eigen-solver tolerances
    tol = d[0] / 3 + 1e-4
    ratio = float(np.max(d[1] / tol))
    rot = np.abs(ours[1] / ours_tr[1] - 1)
    dflt = presets.continuous_slab()
    f_dflt = dflt.eigen(6)[0]
    rows = [[k + 1, theirs[1][k], ours_tr[1][k], d[0][k], d[1][k], tol[k], ours[1][k], rot[k]]
            for k in range(6)]
    fname = _two_mesh_figure(ctx, "opensees_deck", d, tol, meshes, "|f / f_OpenSees - 1|, %")
    return Outcome(error=ratio, tolerance=1.0,
                   error_label="max over modes of fine-mesh difference / tolerance",
                   tolerance_source="difference of two O(h^2) discretisations must fall by "
                   ">= 3x when h halves (d_coarse / 3) + 1e-4 eigen-solver allowance",
                   figure=fname,
                   tables=[md_table(["mode", f"OpenSees {meshes[1]} (Hz)",
                                     "ours, same mass (Hz)", f"diff {meshes[0]}",
                                     f"diff {meshes[1]}", "tolerance",
                                     "ours + rotary inertia (Hz)", "rotary inertia effect"],
                                    rows)],
                   notes=["default preset mesh (50 x 10, consistent mass) frequencies: "
                          + ", ".join(f"{v:.3f}" for v in f_dflt) + " Hz",
                          "the girder_bridge preset is compared with OpenSees in "
                          "opensees-girder-deck"],
                   data={"f_default": f_dflt.tolist()})


def build_opensees_girder(ops, br, element: str = "ShellMITC4") -> None:
    """Build the girder deck ``br`` (``girder_deck``, lumped mass) in OpenSees.

    Deck: ``element`` (ShellMITC4 or ShellDKGQ) + ElasticMembranePlateSection on the same
    mesh (6 DOFs per node).
    Girders and diaphragms: ``elasticBeamColumn`` (Euler-Bernoulli, lumped translational
    mass) between girder nodes ``e`` below the deck nodes, each tied to its deck node by a
    ``rigidLink beam`` (so the girder mass sits at the girder, as in our offset frames).
    Bearings on the deck nodes of the girder lines: w fixed everywhere, u on the first
    support line, v at the centre girder (as in ``girder_deck``).
    """
    m = br.material
    g, dph, e = m["girder"], m["diaphragm"], float(m["girder_offset"])
    xg, yg = br.x_nodes, br.y_nodes
    nxn = xg.size
    et = _opensees_shell_mesh(ops, br, element)
    ops.geomTransf("Linear", 1, 0.0, 0.0, 1.0)
    below: set[int] = set()

    def under(n: int) -> int:
        tag = 1_000_000 + n
        if n not in below:
            below.add(n)
            ops.node(tag, float(xg[(n - 1) % nxn]), float(yg[(n - 1) // nxn]), -e)
            ops.rigidLink("beam", n, tag)
        return tag

    jg = [int(np.argmin(np.abs(yg - yv))) for yv in br.girder_y]
    for j in jg:
        for i in range(nxn - 1):
            n1 = 1 + j * nxn + i
            ops.element("elasticBeamColumn", et, under(n1), under(n1 + 1), g.area, g.E, g.G,
                        g.J, g.Iy, g.Iz, 1, "-mass", g.density * g.area)
            et += 1
    ist = [int(np.argmin(np.abs(xg - s))) for s in br.support_stations]
    if dph is not None:
        for i in ist:
            for j in range(jg[0], jg[-1]):
                n1 = 1 + j * nxn + i
                ops.element("elasticBeamColumn", et, under(n1), under(n1 + nxn), dph.area,
                            dph.E, dph.G, dph.J, dph.Iy, dph.Iz, 1, "-mass",
                            dph.density * dph.area)
                et += 1
    centre = int(np.argmin(np.abs(br.girder_y)))
    for si, i in enumerate(ist):
        for gi, j in enumerate(jg):
            ops.fix(1 + j * nxn + i, 1 if si == 0 else 0, 1 if gi == centre else 0, 1, 0, 0, 0)


def opensees_girder_frequencies(br, k: int = 6, element: str = "ShellMITC4") -> np.ndarray:
    """The first ``k`` frequencies (Hz) of :func:`build_opensees_girder`'s model."""
    try:
        import openseespy.opensees as ops
    except Exception as exc:
        raise NotRun(f"openseespy not importable ({type(exc).__name__}: {exc})") from None
    build_opensees_girder(ops, br, element)
    ops.constraints("Transformation")
    ops.numberer("RCM")
    ops.system("BandGeneral")
    ops.algorithm("Linear")
    ops.integrator("Newmark", 0.5, 0.25)
    ops.analysis("Transient")
    lam = np.array(ops.eigen(k))
    ops.wipe()
    return np.sqrt(lam) / (2 * math.pi)


@case("opensees-girder-deck", "Bridge finite elements",
      "Composite girder deck vs OpenSees (first 6 modes)",
      "preset `girder_bridge` geometry (25 m, 4 AASHTO IV girders, 0.22 m deck, diaphragms) "
      "on 40 x 16 and 80 x 32 meshes, lumped mass without rotary inertia (as OpenSees): "
      "(a) our shell with OpenSees' drilling formulation (`drilling=\"hughes-brezzi-2x2\"`) "
      "vs OpenSees ShellMITC4, the same formulation; (b) our default drilling "
      "(one-point Hughes-Brezzi) vs OpenSees ShellDKGQ, a different shell",
      "the same meshes in OpenSees: ShellMITC4 or ShellDKGQ deck, elasticBeamColumn girders "
      "and diaphragms on rigidLink beam offsets")
def opensees_girder(ctx: Context) -> Outcome:
    import matplotlib.pyplot as plt

    deck = require("vbi_backends.bridges.deck")
    presets = require("vbi_backends.bridges.presets")
    frame = require("vbi_backends.bridges.frame")
    meshes = [(40, 16), (80, 32)]

    def ours(mesh, drilling, rotary=False):
        return deck.girder_deck(
            spans=[25.0], width=9.6, n_girders=4, girder=presets.AASHTO_TYPE_IV,
            deck_thickness=0.22, girder_offset=(54 - 24.73) * presets.IN + 0.11, E=3.0e10,
            nu=0.2, density=2500.0, mesh=mesh, mass="lumped", drilling=drilling,
            rotary_inertia=rotary,
            diaphragm=frame.FrameSection.rectangle(0.3, 1.2, E=3.0e10, density=2500.0))

    rows, fa, fb = [], {}, {}
    for mesh in meshes:
        b2 = ours(mesh, "hughes-brezzi-2x2")
        fa[mesh] = (b2.eigen(6)[0], opensees_girder_frequencies(b2, element="ShellMITC4"))
        b1 = ours(mesh, "hughes-brezzi")
        fb[mesh] = (b1.eigen(6)[0], opensees_girder_frequencies(b1, element="ShellDKGQ"))
    da = {m: np.abs(o / t - 1) for m, (o, t) in fa.items()}
    db = {m: np.abs(o / t - 1) for m, (o, t) in fb.items()}
    coarse, fine = meshes
    # (a) one formulation in two codes: their difference must shrink under refinement at
    # least at first order, i.e. halve when h halves (+1e-4 eigen-solver allowance). Not
    # the 3x of opensees-deck: the 2 x 2 drilling term locks, so neither code is in the
    # asymptotic h^2 range on these meshes (its torsion mode still moves 6 % per halving)
    tol_a = da[coarse] / 2 + 1e-4
    ratio_a = float(np.max(da[fine] / tol_a))
    # (b) two different shells: both discretisation errors, 1 % at this element size
    # (opensees-deck: < 0.7 % on the slab at 0.25 m elements)
    ratio_b = float(np.max(db[fine]) / 0.01)
    f_rot = ours(fine, "hughes-brezzi", rotary=True).eigen(6)[0]
    rot_effect = np.abs(f_rot / fb[fine][0] - 1)
    for label, f, d in (("(a) 2x2 drilling vs ShellMITC4", fa, da),
                        ("(b) default drilling vs ShellDKGQ", fb, db)):
        for m in meshes:
            for kk in range(6):
                rows.append([label, f"{m[0]} x {m[1]}", kk + 1, f[m][1][kk], f[m][0][kk],
                             d[m][kk]])
    fig, ax = plt.subplots(figsize=(5.5, 3))
    for label, d, mk in (("(a) same formulation", da, "o"), ("(b) other shell", db, "s")):
        for m, ls in zip(meshes, ("--", "-")):
            ax.plot(np.arange(1, 7), 100 * d[m], marker=mk, ls=ls,
                    label=f"{label}, {m[0]} x {m[1]}")
    ax.plot(np.arange(1, 7), 100 * tol_a, "k:", lw=0.8, label="tolerance (a), fine mesh")
    ax.axhline(1.0, color="k", ls="--", lw=0.8, label="tolerance (b)")
    ax.set_yscale("log")
    ax.set_xlabel("mode")
    ax.set_ylabel("|f / f_OpenSees - 1|, %")
    ax.legend(fontsize=6)
    fname = ctx.savefig(fig, "opensees_girder_deck")
    lock = fa[coarse][1][1], fa[fine][1][1]
    return Outcome(error=max(ratio_a, ratio_b), tolerance=1.0,
                   error_label="max of (a) fine-mesh difference / tolerance (a) and "
                   "(b) fine-mesh difference / 1 %, over 6 modes",
                   tolerance_source="(a) the difference of two discretisations of one "
                   "formulation must at least halve when h halves (d_coarse / 2 + 1e-4; "
                   "first order, not the 3x of opensees-deck, because the locking 2 x 2 "
                   "drilling term keeps both codes out of the asymptotic h^2 range); "
                   "(b) 1 % for two different shell discretisations at this element size "
                   "(opensees-deck: < 0.7 %)",
                   figure=fname,
                   notes=[f"(a) max difference {100 * da[coarse].max():.2f} % ({coarse[0]} x "
                          f"{coarse[1]}) -> {100 * da[fine].max():.2f} % ({fine[0]} x "
                          f"{fine[1]}); (b) max difference {100 * db[fine].max():.2f} % on "
                          f"{fine[0]} x {fine[1]}",
                          f"the 2 x 2 drilling term locks: OpenSees ShellMITC4's first torsion "
                          f"mode is {lock[0]:.3f} Hz on {coarse[0]} x {coarse[1]} and "
                          f"{lock[1]:.3f} Hz on {fine[0]} x {fine[1]} vs {fb[fine][0][1]:.3f} Hz "
                          "with the one-point term (docs/fem.md: mesh study to 160 x 64)",
                          "our frames' torsional inertia rho (Iy + Iz), which OpenSees' "
                          "elasticBeamColumn lacks, changes modes 1-6 by "
                          + ", ".join(f"{100 * v:.2f}" for v in rot_effect)
                          + " % (the presets keep it)"],
                   tables=[md_table(["comparison", "mesh", "mode", "OpenSees (Hz)", "ours (Hz)",
                                     "rel. difference"], rows)],
                   data={"da": {str(k): v.tolist() for k, v in da.items()},
                         "db": {str(k): v.tolist() for k, v in db.items()}})


def _direct_static_outputs(br, sc, r, steps):
    """Deflections and moments at the recorded outputs of ``K u = -sum N_w^T P0_w`` for the
    wheel positions of ``steps``: a direct sparse solve of the full model."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    xb = sc.to_bridge_x(r.wheel_x)
    f = np.zeros((br.n_dof, len(steps)))
    for k, n in enumerate(steps):
        on = r.on_deck[n]
        f[:, k] = -(br.deck_interpolation(xb[n, on], r.wheel_y[on]).T @ r.static_wheel_load[on])
    u = spla.spsolve(sp.csc_matrix(br.K), f).reshape(br.n_dof, -1)
    return ((br.deck_interpolation(r.output_x, r.output_y) @ u).T,
            (br.moment_interpolation(r.moment_x) @ u).T)


@case("modal-static-correction", "Bridge finite elements",
      "modal backend (20 modes) with the static correction vs the full FE model",
      "H20-44 on both preset decks: quasi-static midspan moment and deflection against a "
      "direct sparse solve; moment and deflection DAF against coupled-fem at 10-35 m/s; "
      "convergence with the mode count with and without the correction (girder_bridge)",
      "direct `scipy.sparse.linalg.spsolve` of the full K (statics); `coupled-fem` = the "
      "full model on the same integrator (dynamics)")
def modal_static_correction(ctx: Context) -> Outcome:
    import matplotlib.pyplot as plt

    be = require("vbi_backends.backends")
    scm = require("vbi_backends.scenario")
    veh = require("vbi_backends.vehicles").h20_44()
    presets = require("vbi_backends.bridges.presets")
    speeds = [15.0, 30.0] if ctx.quick else [10.0, 15.0, 20.0, 25.0, 30.0, 35.0]
    rows, worst = [], 0.0
    for name in ("girder_bridge", "continuous_slab"):
        br = getattr(presets, name)()
        for v in speeds:
            sc = scm.Scenario(bridge=br, vehicle=veh, speed=v)
            rf = be.simulate(sc, backend="coupled-fem")
            rm = be.simulate(sc, backend="modal")
            i = int(np.argmax(rm.static_moment[:, 0]))
            d_ref, m_ref = _direct_static_outputs(br, sc, rm, [i])
            e_s = max(abs(rm.static_moment[i, 0] / m_ref[0, 0] - 1),
                      abs(rm.static_displacement[i, 0] / d_ref[0, 0] - 1))
            g_d = abs(rm.daf() - rf.daf())
            g_m = abs(rm.daf("moment") - rf.daf("moment"))
            worst = max(worst, e_s / 0.005, g_d / 0.005, g_m / 0.005)
            ok = e_s <= 0.005 and g_d <= 0.005 and g_m <= 0.005
            rows.append([name, v, e_s, rf.daf("moment"), g_m, rf.daf(), g_d,
                         "pass" if ok else "FAIL"])
    # convergence with the mode count (girder_bridge, 20 m/s)
    br = presets.girder_bridge()
    sc = scm.Scenario(bridge=br, vehicle=veh, speed=20.0)
    rf = be.simulate(sc, backend="coupled-fem")
    counts = [5, 20, 80] if ctx.quick else [5, 10, 20, 40, 80]
    gaps = {True: [], False: []}
    for k in counts:
        for corr in (True, False):
            r = be.simulate(sc, backend="modal", n_modes=k, static_correction=corr)
            gaps[corr].append(abs(r.daf("moment") - rf.daf("moment")))
    fig, ax = plt.subplots(figsize=(5.5, 3.2))
    ax.semilogy(counts, gaps[False], "o-", label="truncated (static_correction=False)")
    ax.semilogy(counts, gaps[True], "s-", label="static correction (default)")
    ax.axhline(0.005, color="grey", lw=0.7, ls="--", label="issue target 0.005")
    ax.set_xlabel("modes kept")
    ax.set_ylabel("|DAF_moment - coupled-fem|")
    ax.set_title("girder_bridge, H20-44 at 20 m/s", fontsize=9)
    ax.legend(fontsize=7)
    fname = ctx.savefig(fig, "modal_static_correction")
    return Outcome(
        error=worst, tolerance=1.0,
        error_label="max over decks and speeds of (quasi-static error, |DAF gap| for moment "
        "and deflection) / 0.005",
        tolerance_source="issue 13 item 2: quasi-static within 0.5 %, DAF within 0.005 of "
        "coupled-fem at the default 20 modes",
        figure=fname,
        notes=["moment DAF gap vs modes (girder_bridge, 20 m/s), truncated: "
               + ", ".join(f"{k}: {g:.4f}" for k, g in zip(counts, gaps[False]))
               + "; corrected: " + ", ".join(f"{k}: {g:.4f}" for k, g in zip(counts, gaps[True])),
               "the earlier report's 'modal - coupled-fem daf_moment' of +0.018 to +0.059 was "
               "this truncation error"],
        tables=[md_table(["deck", "v (m/s)", "quasi-static error", "DAF_M coupled-fem",
                          "DAF_M gap (abs)", "DAF_w coupled-fem", "DAF_w gap (abs)", "verdict"],
                         rows)])
