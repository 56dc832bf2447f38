"""Girder decks, bearings, damping, presets and imported matrices."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.io
import scipy.linalg
import scipy.sparse as sp

from vbi_backends.bridges.deck import girder_deck, slab
from vbi_backends.bridges.frame import FrameSection
from vbi_backends.bridges.matrices import from_matrices
from vbi_backends.bridges.presets import AASHTO_TYPE_IV, continuous_slab, girder_bridge

GIRDER = FrameSection.rectangle(0.5, 1.2, E=3.5e10, density=2500.0)


def test_girder_deck_composite_beam():
    # 4 girders under a 0.2 m deck, offset 0.7 m: transformed-section beam theory.
    # Residual differences come from shear lag / transverse distribution and the
    # deck's plate action, a few 0.1 % at this width/span; bound 2 %.
    L = 30.0
    br = girder_deck([L], 10.0, n_girders=4, girder=GIRDER, deck_thickness=0.2, girder_offset=0.7,
                     mesh=(30, 8))
    EI, m = br.equivalent_beam_properties()
    f, _ = br.eigen(1)
    assert f[0] == pytest.approx(math.pi / (2 * L**2) * math.sqrt(EI / m), rel=0.02)
    P = 1e5
    load = sum(br.point_load(L / 2, y, -P / 4) for y in br.girder_y)
    u = br.static(load)
    w = float((br.deck_interpolation([L / 2], [0.0]) @ u)[0])
    assert w == pytest.approx(-P * L**3 / (48 * EI), rel=0.02)
    # total section moment is statically determinate: P L / 4 at midspan (nodal load, so the
    # one-sided reconstruction is exact) and P L / 8 at the quarter point
    mom = br.moment_interpolation([L / 2, L / 4]) @ u
    assert mom == pytest.approx([P * L / 4, P * L / 8], rel=1e-6)


def test_girder_offset_stiffens():
    # composite action through the rigid offsets: zero offset = non-composite, far softer
    a = girder_deck([20.0], 8.0, n_girders=3, girder=GIRDER, deck_thickness=0.2,
                    girder_offset=0.0, mesh=(20, 6)).eigen(1)[0][0]
    b = girder_deck([20.0], 8.0, n_girders=3, girder=GIRDER, deck_thickness=0.2,
                    girder_offset=0.7, mesh=(20, 6)).eigen(1)[0][0]
    assert b > 1.3 * a


def test_bearing_springs_rigid_body_frequency():
    # a very stiff slab on soft line bearings bounces at sqrt(k_total / m)
    L, W, t, kb = 10.0, 2.0, 0.5, 1e5
    br = slab(L, W, t, E=1e14, nu=0.0, density=2500.0, mesh=(10, 2), bearing_stiffness=kb)
    f, _ = br.eigen(1)
    k_total = 2 * kb * W                      # two support lines of width W
    m = 2500.0 * t * W * L
    assert f[0] == pytest.approx(math.sqrt(k_total / m) / (2 * math.pi), rel=1e-4)


def test_rayleigh_damping_targets():
    br = slab(20.0, 4.0, 0.6, mesh=(20, 4), damping=0.03)
    f, phi = br.eigen(2)
    zeta = np.einsum("ij,ij->j", phi, br.C @ phi) / (2 * 2 * math.pi * f)
    assert zeta == pytest.approx([0.03, 0.03], rel=1e-6)


@pytest.mark.parametrize("factory, f_doc", [
    (girder_bridge, [4.838, 5.749, 9.251]),
    (continuous_slab, [4.596, 7.536, 9.046]),
])
def test_presets_documented_frequencies(factory, f_doc):
    # the values listed in docs/fem.md (default meshes), to the 4 digits printed there
    br = factory()
    f, _ = br.eigen(3)
    assert f == pytest.approx(f_doc, abs=1.5e-3)


def test_preset_girder_bridge_vs_beam_theory():
    # independent check of the preset's first mode: composite beam, simply supported
    br = girder_bridge()
    EI, m = br.equivalent_beam_properties()
    f1 = math.pi / (2 * 25.0**2) * math.sqrt(EI / m)
    # diaphragm mass and shear lag lower it slightly; 2 % bound
    assert br.eigen(1)[0][0] == pytest.approx(f1, rel=0.02)


def test_preset_continuous_slab_vs_beam_theory():
    # 3-span continuous beam 15-20-15 m: first frequency parameter from the exact
    # transcendental equation, solved here by a fine Euler-Bernoulli FE beam (200 el.)
    br = continuous_slab()
    EI, m = br.equivalent_beam_properties()
    fb = _continuous_beam_f1([15.0, 20.0, 15.0], EI * 1 / (1 - 0.2**2), m)
    # plate: D W = E t^3 W / (12 (1 - nu^2)) for a wide slab; 2 % for the plate/beam difference
    assert br.eigen(1)[0][0] == pytest.approx(fb, rel=0.02)


def _continuous_beam_f1(spans, EI, m, n_el=200):
    import scipy.linalg as sla
    L = sum(spans)
    x = np.linspace(0, L, n_el + 1)
    h = L / n_el
    nd = 2 * (n_el + 1)
    K = np.zeros((nd, nd))
    M = np.zeros((nd, nd))
    ke = EI / h**3 * np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                               [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h * h, -6 * h, 4 * h * h]])
    me = m * h / 420 * np.array([[156, 22 * h, 54, -13 * h],
                                 [22 * h, 4 * h * h, 13 * h, -3 * h * h],
                                 [54, 13 * h, 156, -22 * h],
                                 [-13 * h, -3 * h * h, -22 * h, 4 * h * h]])
    for e in range(n_el):
        d = np.arange(2 * e, 2 * e + 4)
        K[np.ix_(d, d)] += ke
        M[np.ix_(d, d)] += me
    sup = np.concatenate([[0.0], np.cumsum(spans)])
    fixed = [2 * int(np.argmin(np.abs(x - s))) for s in sup]
    free = np.setdiff1d(np.arange(nd), fixed)
    lam = sla.eigh(K[np.ix_(free, free)], M[np.ix_(free, free)], eigvals_only=True,
                   subset_by_index=[0, 0])
    return math.sqrt(lam[0]) / (2 * math.pi)


def test_from_matrices_roundtrip_mtx(tmp_path):
    br = slab(12.0, 3.0, 0.4, mesh=(12, 3))
    scipy.io.mmwrite(str(tmp_path / "M.mtx"), br.M, symmetry="symmetric")
    scipy.io.mmwrite(str(tmp_path / "K.mtx"), br.K, symmetry="symmetric")
    # deck nodes = every mesh node; the supported ones (w restrained) get -1
    X, Y = np.meshgrid(br.x_nodes, br.y_nodes)
    wd = br.free_index[3 * np.arange(X.size)]
    imp = from_matrices(str(tmp_path / "M.mtx"), str(tmp_path / "K.mtx"),
                        coordinates=np.stack([X.ravel(), Y.ravel()], axis=1), deck_dofs=wd)
    assert (imp.x_start, imp.x_end, imp.y_min, imp.y_max) == (0.0, 12.0, -1.5, 1.5)
    assert imp.dimension == 2 and imp.n_dof == br.n_dof
    f0, _ = br.eigen(4)
    f1, _ = imp.eigen(4)
    assert f1 == pytest.approx(f0, rel=1e-10)
    # a load at a node: both interpolations put it on the same DOF
    x, y = br.x_nodes[6], br.y_nodes[1]
    u0 = br.static(br.point_load(x, y, -1e4))
    u1 = imp.static(imp.point_load(x, y, -1e4))
    assert np.allclose(u0, u1, rtol=1e-9, atol=1e-15)
    # barycentric weights sum to 1 inside; near a support part goes to restrained nodes
    rows = imp.deck_interpolation(np.array([5.3, 0.5]), np.array([0.2, 0.0]))
    s = np.asarray(rows.sum(axis=1)).ravel()
    assert s[0] == pytest.approx(1.0) and 0 < s[1] < 1


def test_from_matrices_beam_line():
    # a line of deck nodes: 1D interpolation, dimension 1
    n = 5
    K = sp.diags([np.full(n, 2.0), np.full(n - 1, -1.0), np.full(n - 1, -1.0)], [0, 1, -1])
    M = sp.eye(n)
    br = from_matrices(M, K * 1e6, coordinates=np.arange(1.0, n + 1), deck_dofs=np.arange(n))
    assert br.dimension == 1 and br.x_start == 1.0 and br.x_end == 5.0
    row = br.deck_interpolation(np.array([2.25]), np.array([0.0])).toarray()[0]
    assert row == pytest.approx([0, 0.75, 0.25, 0, 0])


@pytest.mark.parametrize("case, match", [
    ("size", "same shape"),
    ("asym", "symmetric"),
    ("negmass", "M must be positive"),
    ("indefinite", "non-positive pivot"),
    ("dofs", "deck_dofs"),
    ("dup", "duplicate"),
])
def test_from_matrices_bad_input(case, match):
    n = 4
    K = sp.diags([np.full(n, 2.0), np.full(n - 1, -1.0), np.full(n - 1, -1.0)], [0, 1, -1])
    M = sp.eye(n).tocsr()
    coords = np.array([[0.0, -1], [1.0, -1], [0.0, 1], [1.0, 1]])
    dofs = np.arange(n)
    if case == "size":
        M = sp.eye(n + 1)
    elif case == "asym":
        K = K.tolil()
        K[0, 1] = -1.5
    elif case == "negmass":
        M = sp.diags([1.0, -1.0, 1.0, 1.0])
    elif case == "indefinite":
        M = sp.csr_matrix(np.array([[1.0, 2, 0, 0], [2, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]))
    elif case == "dofs":
        dofs = np.array([0, 1, 2, 7])
    elif case == "dup":
        coords = np.array([[0.0, -1], [1.0, -1], [0.0, 1], [0.0, 1]])
    with pytest.raises(ValueError, match=match):
        from_matrices(M, K, coordinates=coords, deck_dofs=dofs)


def test_girder_deck_bad_input():
    with pytest.raises(ValueError, match="n_girders"):
        girder_deck([20.0], 8.0, n_girders=0, girder=GIRDER, deck_thickness=0.2, girder_offset=0.7)
    with pytest.raises(ValueError, match="ny"):
        girder_deck([20.0], 8.0, n_girders=4, girder=GIRDER, deck_thickness=0.2,
                    girder_offset=0.7, mesh=(20, 6))
    with pytest.raises(ValueError, match="girder"):
        girder_deck([20.0], 8.0, n_girders=2, girder="I-beam", deck_thickness=0.2,
                    girder_offset=0.7)
    with pytest.raises(ValueError, match="girder_offset"):
        girder_deck([20.0], 8.0, n_girders=2, girder=GIRDER, deck_thickness=0.2,
                    girder_offset=-0.7)


def test_girder_bridge_torsion_mode_mesh_converged():
    # the torsional mode of the composite deck (girders on rigid offsets) converges under
    # mesh refinement (20 x 8 -> 40 x 16 changes the first 3 modes by < 1.3 %, 80 x 32
    # gives 5.739 Hz); a drilling stiffness that locks (fully integrated Hughes-Brezzi,
    # as OpenSees' ShellMITC4) is mesh-dependent (6.62 -> 6.26 Hz, 40 x 16 -> 80 x 32)
    f_coarse = girder_bridge(mesh=(20, 8)).eigen(3)[0]
    f_fine = girder_bridge(mesh=(40, 16)).eigen(3)[0]
    assert np.all(np.abs(f_coarse / f_fine - 1) < 0.015)
    kw = dict(spans=[25.0], width=9.6, n_girders=4, girder=GIRDER, deck_thickness=0.22,
              girder_offset=0.85)
    f40 = girder_deck(**kw, mesh=(40, 16), drilling="hughes-brezzi-2x2").eigen(2)[0]
    f20 = girder_deck(**kw, mesh=(20, 8), drilling="hughes-brezzi-2x2").eigen(2)[0]
    d40 = girder_deck(**kw, mesh=(40, 16)).eigen(2)[0]
    assert f40[1] > 1.05 * d40[1] and abs(f20[1] / f40[1] - 1) > 0.015


def _drilling_energy(br, k):
    f, phi = br.eigen(k)
    nodes = np.arange(br.x_nodes.size * br.y_nodes.size)
    d = br.mesh_dof(nodes, 5)
    return f, (phi * (br.M @ phi))[d[d >= 0]].sum(axis=0)


def test_no_spurious_drilling_modes_on_fine_meshes():
    # with the drilling rotation free of the membrane ("stabiliser"), smooth theta_z
    # fields cost ~h^2 and pure-theta_z modes fall into the structural band as the mesh
    # is refined (17.5 Hz on 100 x 40); the default (Hughes-Brezzi) keeps them out
    f, ez = _drilling_energy(girder_bridge(mesh=(100, 40), mass="lumped"), 6)
    assert ez.max() < 1e-2 and f[0] == pytest.approx(4.838, abs=2e-3)
    fs, ezs = _drilling_energy(girder_deck(
        spans=[25.0], width=9.6, n_girders=4, girder=AASHTO_TYPE_IV, deck_thickness=0.22,
        girder_offset=0.853, E=3.0e10, mesh=(100, 40), mass="lumped", drilling="stabiliser",
        diaphragm=FrameSection.rectangle(0.3, 1.2, E=3.0e10, density=2500.0)), 6)
    assert ezs.max() > 0.5 and fs[ezs.argmax()] < 25.0


def test_rotary_inertia_flag_keeps_offset_lever_arm():
    # rotary_inertia=False removes the shells' and frames' own rotary inertia only: the
    # total translational mass is unchanged, and the girder mass still acts at its
    # offset (the torsional inertia about the deck axis stays > 0)
    kw = dict(spans=[20.0], width=8.0, n_girders=2, girder=GIRDER, deck_thickness=0.2,
              girder_offset=0.7, mesh=(10, 4), mass="lumped")
    a, b = girder_deck(**kw), girder_deck(**kw, rotary_inertia=False)
    nodes = np.arange(a.x_nodes.size * a.y_nodes.size)
    for loc in (0, 2):
        d = a.mesh_dof(nodes, loc)
        ones = np.where(np.isin(np.arange(a.n_dof), d[d >= 0]), 1.0, 0.0)
        assert ones @ (b.M @ ones) == pytest.approx(ones @ (a.M @ ones), rel=1e-12)
    d = a.mesh_dof(nodes, 3)
    d = d[d >= 0]
    assert np.all(b.M.diagonal()[d] <= a.M.diagonal()[d]) and b.M.diagonal()[d].sum() > 0
    assert b.M.diagonal()[d].sum() < a.M.diagonal()[d].sum()
    with pytest.raises(ValueError, match="drilling"):
        girder_deck(**kw, drilling="allman")


def test_girder_deck_matches_opensees_with_its_drilling_formulation():
    # code-to-code: with OpenSees' drilling term (2 x 2 Hughes-Brezzi, gamma = G t) and
    # no rotary inertia (its lumped masses are translational), our girder deck and the
    # same mesh in OpenSees (ShellMITC4 + elasticBeamColumn on rigidLink offsets) are two
    # discretisations of one formulation. Bound 1 %: the shell discretisation error at this
    # element size (the slab comparison opensees-deck differs < 0.7 %); measured 0.82 %,
    # falling to 0.20 % on 80 x 32 (validation case opensees-girder-deck).
    # openseespy raises RuntimeError (not ImportError) when Debian's libblas3 is missing
    try:
        import openseespy.opensees  # noqa: F401
    except (ImportError, RuntimeError) as exc:
        pytest.skip(f"openseespy cannot be imported here: {exc}")
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    from validation.cases_fem import opensees_girder_frequencies

    br = girder_deck(spans=[25.0], width=9.6, n_girders=4, girder=AASHTO_TYPE_IV,
                     deck_thickness=0.22, girder_offset=0.853, E=3.0e10, mesh=(40, 16),
                     mass="lumped", drilling="hughes-brezzi-2x2", rotary_inertia=False,
                     diaphragm=FrameSection.rectangle(0.3, 1.2, E=3.0e10, density=2500.0))
    ours = br.eigen(6)[0]
    theirs = opensees_girder_frequencies(br)
    assert np.max(np.abs(ours / theirs - 1)) < 0.01


# ---------------------------------------------------------------------------------------------
# regression: the staged girder_deck / slab builders reproduce the former single-function build
_REFERENCE = Path(__file__).with_name("data") / "deck_reference.npz"
_MATRICES = ("K", "M", "C", "moment_rows", "girder_moment_rows", "bearing_stiffness_rows",
             "bearing_mass_rows")


def _reference_decks():
    """The configurations of tests/data/deck_reference.npz (written by the former build:
    one girder_deck function of 182 lines; the file stores what it returned)."""
    g = FrameSection.rectangle(0.4, 1.0, E=3.4e10, density=2500.0)
    return {
        "preset": lambda: girder_bridge(mesh=(6, 8)),
        "two_span": lambda: girder_deck([12.0, 9.0], 7.2, n_girders=3, girder=g,
                                        deck_thickness=0.2, girder_offset=0.6, mesh=(7, 6),
                                        bearing_stiffness=2e9, mass="lumped",
                                        rotary_inertia=False, drilling="stabiliser",
                                        diaphragm=FrameSection.rectangle(0.3, 0.8)),
        "one_girder": lambda: girder_deck([10.0], 3.0, n_girders=1, girder=g, deck_thickness=0.25,
                                          girder_offset=0.0, mesh=(5, 2)),
        "cslab": lambda: continuous_slab(mesh=(9, 3)),
        "slab_edges": lambda: slab(8.0, 5.0, 0.3, mesh=(6, 4), supports="edges",
                                   bearing_stiffness=1e8),
    }


def _stored(ref, key: str) -> np.ndarray:
    if key + ".data" in ref:
        return sp.csr_matrix((ref[key + ".data"], ref[key + ".indices"], ref[key + ".indptr"]),
                             shape=tuple(ref[key + ".shape"])).toarray()
    return ref[key]


# Round-off of the assembly (relative to the largest entry): an entry is a sum of <= 16
# element contributions (<= 4 shells + girder, diaphragm and bearing terms at a node), each
# a Gauss sum and offset transform T^T k T of <= 64 rounded operations: 16 * 64 eps.
_ASSEMBLY_TOL = 16 * 64 * np.finfo(float).eps   # 2.3e-13


def _eigen_tol(K: np.ndarray, M: np.ndarray) -> tuple[float, np.ndarray]:
    """Relative round-off of the lowest eigenvalues of (K, M) from a backward-stable dense
    solver (Cholesky reduction, then tridiagonal QR): ``|d lam_i| <= p(n) eps lam_max``
    (the norm of the reduced matrix), ``p(n) = sqrt(n)`` the usual growth; returns
    ``(p(n) eps lam_max, eigenvalues)``. Different LAPACK / BLAS kernels (CPU
    classes) change the computed eigenvalues within this bound."""
    lam = scipy.linalg.eigh(K, M, eigvals_only=True)
    return math.sqrt(K.shape[0]) * np.finfo(float).eps * lam[-1], lam


def _check_damping(name, br, ref) -> None:
    """C = a0 M + a1 K (Rayleigh): (a0, a1) come from the two lowest eigenvalues, so they
    carry the eigensolver's round-off; with zeta1 = zeta2, a0 = 4 pi zeta f1 f2 / (f1 + f2)
    and a1 = zeta / (pi (f1 + f2)) have relative errors <= d lam / lam (f = sqrt(lam) / 2 pi
    halves it, a0 adds two). The stored C (another machine's eigensolver) agrees within that
    times |a0| |M| + |a1| |K|; the deck's own C is a0 M + a1 K to assembly round-off.
    Measured on an AVX2 machine against the AVX-512 reference: preset 2.3e-11 (bound
    4.7e-9), cslab 2.3e-12 (bound 1.7e-10)."""
    K, M = _stored(ref, f"{name}.K"), _stored(ref, f"{name}.M")
    a0, a1 = br.rayleigh
    scale = np.max(abs(a0) * np.abs(M) + abs(a1) * np.abs(K))
    got = sp.csr_matrix(br.C).toarray()
    np.testing.assert_allclose(got, a0 * br.M.toarray() + a1 * br.K.toarray(), rtol=0,
                               atol=_ASSEMBLY_TOL * scale, err_msg=f"{name}.C = a0 M + a1 K")
    if a0 == a1 == 0.0:
        np.testing.assert_array_equal(got, _stored(ref, f"{name}.C"))   # no damping
        return
    dlam, lam = _eigen_tol(K, M)
    tol = dlam / lam[0]
    if f"{name}.scalars" in ref:
        np.testing.assert_allclose(br.rayleigh, ref[f"{name}.scalars"][2:4], rtol=tol)
    np.testing.assert_allclose(got, _stored(ref, f"{name}.C"), rtol=0,
                               atol=(tol + _ASSEMBLY_TOL) * scale, err_msg=f"{name}.C")


@pytest.mark.parametrize("name", list(_reference_decks()))
def test_deck_builders_reproduce_the_former_build(name):
    ref = np.load(_REFERENCE)
    br = _reference_decks()[name]()
    for attr in _MATRICES:
        if f"{name}.{attr}.data" not in ref or attr == "C":
            continue
        want = _stored(ref, f"{name}.{attr}")
        got = sp.csr_matrix(getattr(br, attr)).toarray()
        # same operations (stored by the former build, maybe on another CPU class):
        # equal to assembly round-off of the largest entry
        np.testing.assert_allclose(got, want, rtol=0, atol=_ASSEMBLY_TOL * np.max(np.abs(want)),
                                   err_msg=f"{name}.{attr}")
    if f"{name}.C.data" in ref:
        _check_damping(name, br, ref)
    if f"{name}.free_index" in ref:
        for attr in ("free_index", "x_nodes", "y_nodes", "girder_y", "bearing_xy",
                     "bearing_nodes", "moment_centres"):
            # integer indices and mesh coordinates (exact decimal arithmetic on the inputs)
            np.testing.assert_array_equal(np.asarray(getattr(br, attr)), ref[f"{name}.{attr}"])
        scalars = ref[f"{name}.scalars"]
        np.testing.assert_allclose([br.equivalent_EI, br.mass_per_length,
                                    float(br.bearing_rigid)], scalars[[0, 1, 4]],
                                   rtol=_ASSEMBLY_TOL)
    if name == "two_span":   # lumped translational mass only: M is singular, no eigh
        return
    # modal frequencies unchanged (generalised eigenproblem of the stored K, M): f_i carries
    # half the relative round-off of lam_i, <= p(n) eps lam_max / lam_i (see _eigen_tol)
    dlam, lam = _eigen_tol(_stored(ref, f"{name}.K"), _stored(ref, f"{name}.M"))
    f_ref = np.sqrt(np.abs(lam[:4])) / (2 * math.pi)
    rtol = 0.5 * dlam / np.abs(lam[:4]) + _ASSEMBLY_TOL
    # (atol: the one-girder deck has a zero-energy mode in plan, computed as 0 or ~1e-5 Hz)
    got = br.eigen(4)[0]
    assert np.all(np.abs(got - f_ref) <= rtol * f_ref + 1e-3), (got, f_ref)
