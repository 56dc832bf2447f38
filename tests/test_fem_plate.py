"""Plate (MITC4), membrane, flat-shell and frame elements against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vbi_backends.bridges import plate
from vbi_backends.bridges.deck import slab
from vbi_backends.bridges.frame import FrameSection, frame3d
from vbi_backends.bridges.plate import MITC4, Q4Membrane, bending_rigidity, flat_shell

# thin steel plate, a/t = 200: Kirchhoff (Navier) theory is the reference; the Mindlin
# correction to the frequencies is O((t/a)^2) ~ 1e-4 relative, far below the tolerances.
A, B, T, E, NU, RHO = 2.0, 1.0, 0.01, 2.1e11, 0.3, 7800.0
D = bending_rigidity(E, NU, T)


def navier_frequencies(k: int) -> np.ndarray:
    f = [math.pi / 2 * (m**2 / A**2 + n**2 / B**2) * math.sqrt(D / (RHO * T))
         for m in range(1, 8) for n in range(1, 8)]
    return np.sort(f)[:k]


def navier_centre_deflection(P: float = 1.0, nterms: int = 2000, a: float = A, b: float = B,
                             d: float = D) -> float:
    """Navier's double series for a central point load (only odd m, n contribute)."""
    m = np.arange(1, nterms, 2)[:, None]
    n = np.arange(1, nterms, 2)[None, :]
    return 4 * P / (math.pi**4 * a * b * d) * float(np.sum(1 / (m**2 / a**2 + n**2 / b**2) ** 2))


def navier_plate(mesh, **kw):
    return slab(A, B, T, E=E, nu=NU, density=RHO, mesh=mesh, supports="edges", **kw)


def centre_deflection(br) -> float:
    u = br.static(br.point_load(A / 2, 0.0, -1.0))
    return -float((br.deck_interpolation([A / 2], [0.0]) @ u)[0])


def test_navier_series_reference():
    # the reference itself: square plate, w = 0.01160 P a^2 / D (Timoshenko &
    # Woinowsky-Krieger, Theory of plates and shells, Table 23, 4 digits); b/a = 2 (our
    # plate seen the other way round): 0.01651 P b^2 / D with b the short side
    assert navier_centre_deflection(a=1.0, b=1.0, d=1.0) == pytest.approx(0.01160, rel=1e-3)
    assert navier_centre_deflection(d=1.0) == pytest.approx(0.01651 * B**2, rel=1e-3)
    # truncation: the double-series tail decays like 1/N^2 (5e-6 at N = 400, ~2e-7 at 2000)
    assert abs(navier_centre_deflection(nterms=1000) / navier_centre_deflection() - 1) < 2e-6


def test_navier_frequencies_within_1pct():
    # stated mesh 40 x 20 (h = 0.05 m); discretisation error O(h^2) ~ 0.5 % for mode 3
    br = navier_plate((40, 20))
    f, _ = br.eigen(3)
    err = f / navier_frequencies(3) - 1
    assert np.all(np.abs(err) < 0.01), err


def test_navier_point_load_within_1pct():
    # stated mesh 32 x 16; error O(h^2) (0.2 %) plus the Mindlin point-load term
    # ~ 4 (t/a)^2 ln(a/h) ~ 0.1 %
    br = navier_plate((32, 16))
    assert abs(centre_deflection(br) / navier_centre_deflection() - 1) < 0.01


def test_mesh_convergence_order():
    # bilinear MITC4: frequency error O(h^2); fitted slope within 0.2 of 2
    hs, errs, derr = [], [], []
    wref = navier_centre_deflection()
    for nx in (8, 16, 32):
        br = navier_plate((nx, nx // 2))
        f, _ = br.eigen(1)
        hs.append(A / nx)
        errs.append(abs(f[0] / navier_frequencies(1)[0] - 1))
        derr.append(abs(centre_deflection(br) / wref - 1))
    slope = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert abs(slope - 2.0) < 0.2, slope
    # point-load deflection: O(h^2) until the Mindlin log term (~0.1 %) appears
    slope_w = np.polyfit(np.log(hs), np.log(derr), 1)[0]
    assert slope_w > 1.7, slope_w


def test_no_shear_locking_very_thin():
    # a/t = 2e4: a locking element would be orders of magnitude too stiff;
    # MITC4 keeps the thin-plate accuracy (same 1 % bound as at a/t = 200)
    t = A / 2e4
    br = slab(A, B, t, E=E, nu=NU, density=RHO, mesh=(32, 16), supports="edges")
    u = br.static(br.point_load(A / 2, 0.0, -1.0))
    w = -float((br.deck_interpolation([A / 2], [0.0]) @ u)[0])
    ref = navier_centre_deflection() * (T / t) ** 3
    assert abs(w / ref - 1) < 0.01


def test_lumped_mass_converges_too():
    br = navier_plate((40, 20), mass="lumped")
    f, _ = br.eigen(1)
    assert abs(f[0] / navier_frequencies(1)[0] - 1) < 0.01


def test_element_rigid_body_modes():
    xy = np.array([[[0.0, 0.0], [1.3, 0.1], [1.2, 0.9], [-0.1, 1.0]]])   # distorted quad
    lam = np.linalg.eigvalsh(MITC4.stiffness(xy, E, NU, 0.05)[0])
    assert np.sum(lam < 1e-9 * lam.max()) == 3                   # w, tx, ty rigid modes
    lam = np.linalg.eigvalsh(Q4Membrane.stiffness(xy, E, NU, 0.05)[0])
    assert np.sum(lam < 1e-9 * lam.max()) == 3
    ke, me = flat_shell(xy, E, NU, 0.05, RHO)
    assert np.allclose(ke[0], ke[0].T) and np.all(np.linalg.eigvalsh(me[0]) > 0)
    # a rigid rotation about z (u = -y th, v = x th, theta_z = th) has zero energy
    u = np.zeros(24)
    u[0::6], u[1::6], u[5::6] = -xy[0, :, 1], xy[0, :, 0], 1.0
    assert abs(u @ ke[0] @ u) < 1e-9 * np.abs(ke).max()


@pytest.mark.parametrize("model", plate.DRILLING_MODELS)
def test_drilling_rigid_motions_and_rank(model):
    xy = np.array([[[0.0, 0.0], [1.3, 0.1], [1.2, 0.9], [-0.1, 1.0]]])   # distorted quad
    k = plate.drilling_stiffness(xy, 1e10, 0.2, model)[0]             # DOFs (u, v, tz) x 4
    assert np.allclose(k, k.T) and np.linalg.eigvalsh(k).min() > -1e-9 * np.abs(k).max()
    rigid = np.zeros((3, 12))
    rigid[0, 0::3] = rigid[1, 1::3] = 1.0                             # translations
    rigid[2, 0::3], rigid[2, 1::3], rigid[2, 2::3] = -xy[0, :, 1], xy[0, :, 0], 1.0
    assert np.abs(rigid @ k @ rigid.T).max() < 1e-9 * np.abs(k).max()
    # theta_z alone (u = v = 0): the stabiliser sees the 3 non-constant patterns, the
    # one-point penalty the element mean, the 2 x 2 penalty all 4 patterns
    lam = np.linalg.eigvalsh(k[2::3, 2::3])
    rank = int(np.sum(lam > 1e-9 * lam.max()))
    assert rank == {"stabiliser": 3, "hughes-brezzi": 4, "hughes-brezzi-2x2": 4}[model]


def test_drilling_bad_model():
    xy = np.array([[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]])
    with pytest.raises(ValueError, match="drilling"):
        plate.drilling_stiffness(xy, 1e10, 0.2, "allman")


@pytest.mark.parametrize("model", ["hughes-brezzi", "stabiliser"])
def test_drilling_checkerboard_mode_closed_form(model):
    # On a mesh of flat shells the nodal theta_z checkerboard (+1/-1) has zero element
    # mean and no in-plane motion, so only the stabiliser DF G t A (I - 11^T/4) acts:
    # K c = DF G t (sum A) c and M c = rho t^3/12 (sum A / 4) c at every node, the
    # eigenvalue omega^2 = 48 DF G / (rho t^2) exactly, whatever the mesh (the lowest
    # spurious drilling mode of a deck with the default drilling, documented in fem.md).
    nx, ny, t, G = 5, 3, 0.22, E / (2 * (1 + NU))
    xs, ys = np.linspace(0, 2.5, nx + 1), np.linspace(0, 1.2, ny + 1) ** 1.3
    quads = np.array([[j * (nx + 1) + i, j * (nx + 1) + i + 1, (j + 1) * (nx + 1) + i + 1,
                       (j + 1) * (nx + 1) + i] for j in range(ny) for i in range(nx)])
    X, Y = np.meshgrid(xs, ys)
    xy = np.stack([X.ravel(), Y.ravel()], axis=1)[quads]
    ke, me = flat_shell(xy, E, NU, t, RHO, lumped=True, drilling=model)
    n = (nx + 1) * (ny + 1)
    K, M = np.zeros((6 * n, 6 * n)), np.zeros((6 * n, 6 * n))
    dofs = (6 * quads[:, :, None] + np.arange(6)).reshape(-1, 24)
    for d, k, m in zip(dofs, ke, me):
        K[np.ix_(d, d)] += k
        M[np.ix_(d, d)] += m
    c = np.zeros(6 * n)
    ii, jj = np.meshgrid(np.arange(nx + 1), np.arange(ny + 1))
    c[5::6] = (-1.0) ** (ii + jj).ravel()
    lam = 48 * plate.DRILL_FACTOR * G / (RHO * t**2)
    assert np.allclose(K @ c, lam * (M @ c), rtol=0, atol=1e-10 * np.abs(K @ c).max())


def test_element_mass_total():
    xy = np.array([[[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]]])
    me = MITC4.mass(xy, RHO, 0.1)[0]
    ones = np.zeros(12)
    ones[0::3] = 1.0
    assert ones @ me @ ones == pytest.approx(RHO * 0.1 * 2.0, rel=1e-12)


def test_narrow_slab_is_a_beam():
    # nu = 0 strip on two line supports: EI = E t^3 W / 12; shear deformation adds
    # P L / (4 k G A) ~ 0.2 % at L/t = 40
    L, W, t = 20.0, 1.0, 0.5
    br = slab(L, W, t, E=3.5e10, nu=0.0, density=2500.0, mesh=(40, 2))
    EI = 3.5e10 * t**3 * W / 12
    u = br.static(br.point_load(L / 2, 0.0, -1e5))
    w = float((br.deck_interpolation([L / 2], [0.0]) @ u)[0])
    assert w == pytest.approx(-1e5 * L**3 / (48 * EI), rel=5e-3)
    f, _ = br.eigen(2)
    fb = [(k * math.pi / L) ** 2 * math.sqrt(EI / (2500.0 * t * W)) / (2 * math.pi)
          for k in (1, 2)]
    assert f == pytest.approx(fb, rel=1e-2)   # h^2 error 0.02 %, rotary inertia/shear 0.1 %
    # total sagging moment = statics (determinate): P x / 2 at x = L/4 (linear in x, so the
    # column-centre interpolation is exact up to round-off)
    m = br.moment_interpolation([L / 4, L / 8]) @ u
    assert m == pytest.approx([1e5 * L / 8, 1e5 * L / 16], rel=1e-6)


def test_two_span_slab_reaction_free_moment():
    # two equal spans, central point load in span 1: interior support moment
    # = -3 P L / 32 (three-moment equation); the one-sided reconstruction is exact for
    # the linear moment on each side of the support (0.1 % left for shear deformation)
    L = 10.0
    br = slab(2 * L, 1.0, 0.3, E=3.5e10, nu=0.0, density=2500.0, spans=[L, L], mesh=(80, 1))
    u = br.static(br.point_load(L / 2, 0.0, -1.0))
    m_support = float((br.moment_interpolation([L]) @ u)[0])
    assert m_support == pytest.approx(-3 * L / 32, rel=5e-3)
    m_load = float((br.moment_interpolation([L / 2]) @ u)[0])
    assert m_load == pytest.approx(13 * L / 64, rel=5e-3)   # 13 P L / 64 under the load


def test_deck_interpolation_partition_of_unity():
    br = slab(10.0, 4.0, 0.3, mesh=(10, 4))
    rng = np.random.default_rng(1)
    x = rng.uniform(1.0, 9.0, 50)         # away from the support lines (constrained w)
    y = rng.uniform(-2.0, 2.0, 50)
    rows = br.deck_interpolation(x, y)
    assert rows.shape == (50, br.n_dof)
    assert np.allclose(np.asarray(rows.sum(axis=1)).ravel(), 1.0)
    off = br.deck_interpolation(np.array([-1.0, 5.0]), np.array([0.0, 3.0]))
    assert off.nnz == 0


def test_frame_cantilever_and_offset():
    sec = FrameSection(area=0.02, Iy=3e-4, Iz=1e-4, J=2e-4, E=2.1e11, density=7850.0)
    L, P = 3.0, 1e3
    ke, _ = frame3d(np.array([[0.0, 0, 0]]), np.array([[L, 0, 0]]), sec)
    k = ke[0][6:, 6:]                                      # node 1 clamped
    f = np.zeros(6)
    f[2] = -P
    u = np.linalg.solve(k, f)
    assert u[2] == pytest.approx(-P * L**3 / (3 * sec.E * sec.Iy), rel=1e-10)
    assert u[4] == pytest.approx(P * L**2 / (2 * sec.E * sec.Iy), rel=1e-10)  # ty = -w'
    f = np.zeros(6)
    f[1] = P
    u = np.linalg.solve(k, f)
    assert u[1] == pytest.approx(P * L**3 / (3 * sec.E * sec.Iz), rel=1e-10)
    # rigid offset e: an axial end load on the offset axis gives the node a moment F e
    e = 0.4
    off = np.array([0.0, 0.0, -e])
    ke, _ = frame3d(np.array([[0.0, 0, 0]]), np.array([[L, 0, 0]]), sec, off, off)
    d = np.zeros(12)
    d[6] = 1e-4                                            # stretch: node 2 moves in x
    fint = ke[0] @ d
    assert fint[6] == pytest.approx(sec.E * sec.area / L * 1e-4, rel=1e-10)
    # nodal moment = d x F with d = (0, 0, -e), F = (N, 0, 0): M_y = -e N
    assert fint[10] == pytest.approx(-e * fint[6], rel=1e-10)


def test_frame_mass_total_and_offset_inertia():
    sec = FrameSection.rectangle(0.4, 1.0, E=3.5e10, density=2500.0)
    e = 0.6
    off = np.array([0.0, 0.0, -e])
    _, me = frame3d(np.array([[0.0, 0, 0]]), np.array([[2.0, 0, 0]]), sec, off, off)
    m = sec.density * sec.area * 2.0
    ux = np.zeros(12)
    ux[[0, 6]] = 1.0
    assert ux @ me[0] @ ux == pytest.approx(m, rel=1e-12)
    # a unit rotation about x of both nodes moves the offset axis by e laterally:
    # inertia = m e^2 + rho Jp L
    rx = np.zeros(12)
    rx[[3, 9]] = 1.0
    jp = sec.density * (sec.Iy + sec.Iz) * 2.0
    assert rx @ me[0] @ rx == pytest.approx(m * e**2 + jp, rel=1e-12)


@pytest.mark.parametrize("kw, match", [
    (dict(mesh=(1, 2)), "mesh"),
    (dict(mesh=(4.5, 2)), "mesh"),
    (dict(spans=[5.0, 4.0]), "spans"),
    (dict(supports="clamped"), "supports"),
    (dict(nu=0.6), "nu"),
    (dict(thickness=-0.1), "thickness"),
    (dict(mass="diagonal"), "mass"),
])
def test_slab_bad_input(kw, match):
    args = dict(length=10.0, width=2.0, thickness=0.3)
    args.update(kw)
    with pytest.raises(ValueError, match=match):
        slab(**args)
