"""Plate and flat-shell finite elements for bridge decks (vectorised over elements).

Elements are written for a deck lying in the global ``x``-``y`` plane
(``x`` longitudinal, ``y`` lateral, + left; ``z`` up), which is what the
deck generators of :mod:`vbi_backends.bridges.deck` build. Every routine
takes the corner coordinates of ALL elements at once, shape ``(ne, 4, 2)``
(counter-clockwise), and returns stacked element matrices; there is no
Python loop over elements.

Sign conventions (right-handed ``x, y, z``):

* plate DOFs per node ``(w, theta_x, theta_y)``: vertical displacement (m,
  up +) and rotations about ``x`` and ``y`` (rad, right-hand rule), so that
  a point at height ``z`` above the mid-surface moves ``u = z theta_y``,
  ``v = -z theta_x``; in the Kirchhoff limit ``theta_y = -dw/dx`` and
  ``theta_x = dw/dy``;
* curvatures ``kappa = (d theta_y/dx, -d theta_x/dy, d theta_y/dy - d theta_x/dx)``;
  moment resultants ``m = D_b kappa`` (N m/m) with ``m_xx = int sigma_xx z dz``,
  so a SAGGING bending moment is ``-m_xx``;
* transverse shear strains ``gamma_xz = dw/dx + theta_y``,
  ``gamma_yz = dw/dy - theta_x``;
* shell DOFs per node ``(u, v, w, theta_x, theta_y, theta_z)``.

Elements
--------
:class:`MITC4`
    The Bathe-Dvorkin (1985) 4-node Reissner-Mindlin plate: bilinear
    ``w, theta``, 2 x 2 Gauss bending, transverse shear from the assumed
    covariant strain field tied at the mid-side points, which removes shear
    locking (thin plates converge at the Kirchhoff rate).
:class:`Q4Membrane`
    Bilinear plane-stress membrane, 2 x 2 Gauss.
:func:`flat_shell`
    MITC4 + Q4 membrane + a drilling stiffness on ``theta_z`` (24 x 24 per
    element), Hughes-Brezzi by default (:func:`drilling_stiffness`).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "MITC4",
    "Q4Membrane",
    "bending_rigidity",
    "drilling_stiffness",
    "flat_shell",
    "shape_functions",
]

# corner natural coordinates, counter-clockwise
_RI = np.array([-1.0, 1.0, 1.0, -1.0])
_SI = np.array([-1.0, -1.0, 1.0, 1.0])
_G = 1.0 / math.sqrt(3.0)
GAUSS_2x2 = np.array([[-_G, -_G], [_G, -_G], [_G, _G], [-_G, _G]])  # weights all 1
SHEAR_CORRECTION = 5.0 / 6.0


def shape_functions(r: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bilinear shape functions of the 4-node quadrilateral.

    Parameters
    ----------
    r, s : ndarray, shape (m,)
        Natural coordinates in [-1, 1].

    Returns
    -------
    N, dN_dr, dN_ds : ndarray, shape (m, 4)
        Values and natural derivatives at each point.
    """
    r = np.asarray(r, dtype=float)[..., None]
    s = np.asarray(s, dtype=float)[..., None]
    n = 0.25 * (1 + r * _RI) * (1 + s * _SI)
    dr = 0.25 * _RI * (1 + s * _SI)
    ds = 0.25 * _SI * (1 + r * _RI)
    return n, dr, ds


def bending_rigidity(E: float, nu: float, t: float) -> float:
    """Plate bending rigidity ``D = E t^3 / (12 (1 - nu^2))``, N m."""
    return E * t**3 / (12.0 * (1.0 - nu**2))


def _plane_stress(E: float, nu: float) -> np.ndarray:
    return E / (1 - nu**2) * np.array([[1, nu, 0], [nu, 1, 0], [0, 0, (1 - nu) / 2]])


def _jacobian(xy: np.ndarray, r: float, s: float):
    """Jacobian at (r, s) for all elements: J (ne, 2, 2), detJ (ne,), Jinv,
    N (4,), dN/drs (2, 4)."""
    n, dr, ds = shape_functions(np.array([r]), np.array([s]))
    dn = np.vstack([dr[0], ds[0]])                     # (2, 4)
    jac = np.einsum("ak,ekb->eab", dn, xy)             # (ne, 2, 2): [[x_r, y_r], [x_s, y_s]]
    det = jac[:, 0, 0] * jac[:, 1, 1] - jac[:, 0, 1] * jac[:, 1, 0]
    if np.any(det <= 0):
        bad = int(np.flatnonzero(det <= 0)[0])
        raise ValueError(f"element {bad} is degenerate or not counter-clockwise "
                         f"(Jacobian determinant {det[bad]:.3g})")
    inv = np.empty_like(jac)
    inv[:, 0, 0] = jac[:, 1, 1] / det
    inv[:, 1, 1] = jac[:, 0, 0] / det
    inv[:, 0, 1] = -jac[:, 0, 1] / det
    inv[:, 1, 0] = -jac[:, 1, 0] / det
    return jac, det, inv, n[0], dn


class MITC4:
    """MITC4 Reissner-Mindlin plate element (Bathe & Dvorkin 1985).

    Element DOF order: node-major ``[w1, tx1, ty1, w2, ...]`` (12 DOFs).
    All methods are vectorised over elements: ``xy`` has shape ``(ne, 4, 2)``, m.
    """

    ndof = 12

    @staticmethod
    def bending_B(xy: np.ndarray, r: float, s: float) -> tuple[np.ndarray, np.ndarray]:
        """Curvature matrix ``kappa = B u_e`` at ``(r, s)``.

        Returns
        -------
        B : ndarray, shape (ne, 3, 12)
            1/m per rad.
        detJ : ndarray, shape (ne,)
        """
        _, det, inv, _, dn = _jacobian(xy, r, s)
        dxy = np.einsum("eab,bk->eak", inv, dn)          # (ne, 2, 4): dN/dx, dN/dy
        ne = xy.shape[0]
        b = np.zeros((ne, 3, 12))
        b[:, 0, 2::3] = dxy[:, 0]            # d ty / dx
        b[:, 1, 1::3] = -dxy[:, 1]           # -d tx / dy
        b[:, 2, 2::3] = dxy[:, 1]            # d ty / dy
        b[:, 2, 1::3] = -dxy[:, 0]           # -d tx / dx
        return b, det

    @staticmethod
    def _covariant_shear_rows(xy: np.ndarray, r: float, s: float, which: int) -> np.ndarray:
        """Row (ne, 12) of the covariant shear strain ``gamma_r`` (which=0) or
        ``gamma_s`` (which=1) computed from the displacement field at (r, s)."""
        jac, _, _, n, dn = _jacobian(xy, r, s)
        xa, ya = jac[:, which, 0], jac[:, which, 1]      # x_r, y_r (or x_s, y_s)
        ne = xy.shape[0]
        row = np.zeros((ne, 12))
        row[:, 0::3] = dn[which][None, :]
        row[:, 1::3] = -ya[:, None] * n[None, :]
        row[:, 2::3] = xa[:, None] * n[None, :]
        return row

    @classmethod
    def shear_B(cls, xy: np.ndarray, r: float, s: float) -> tuple[np.ndarray, np.ndarray]:
        """Assumed (MITC) transverse shear strain matrix at ``(r, s)``.

        The covariant strains ``gamma_r`` are tied at ``(0, +-1)`` and
        ``gamma_s`` at ``(+-1, 0)`` and interpolated linearly in the other
        coordinate, then transformed to Cartesian ``(gamma_xz, gamma_yz)``.

        Returns
        -------
        B : ndarray, shape (ne, 2, 12)
        detJ : ndarray, shape (ne,)
        """
        ga = cls._covariant_shear_rows(xy, 0.0, 1.0, 0)
        gc = cls._covariant_shear_rows(xy, 0.0, -1.0, 0)
        gd = cls._covariant_shear_rows(xy, 1.0, 0.0, 1)
        gb = cls._covariant_shear_rows(xy, -1.0, 0.0, 1)
        g_r = 0.5 * (1 + s) * ga + 0.5 * (1 - s) * gc
        g_s = 0.5 * (1 + r) * gd + 0.5 * (1 - r) * gb
        _, det, inv, _, _ = _jacobian(xy, r, s)
        cov = np.stack([g_r, g_s], axis=1)                # (ne, 2, 12)
        return np.einsum("eab,ebk->eak", inv, cov), det

    @classmethod
    def stiffness(cls, xy: np.ndarray, E: float, nu: float, t: float) -> np.ndarray:
        """Element stiffness matrices, shape (ne, 12, 12), N/m, N, N m."""
        db = _plane_stress(E, nu) * t**3 / 12.0
        ds = SHEAR_CORRECTION * E / (2 * (1 + nu)) * t * np.eye(2)
        ke = np.zeros((xy.shape[0], 12, 12))
        for r, s in GAUSS_2x2:
            bb, det = cls.bending_B(xy, r, s)
            bs, _ = cls.shear_B(xy, r, s)
            ke += np.einsum("eai,ab,ebj->eij", bb, db, bb) * det[:, None, None]
            ke += np.einsum("eai,ab,ebj->eij", bs, ds, bs) * det[:, None, None]
        return ke

    @staticmethod
    def mass(xy: np.ndarray, density: float, t: float, lumped: bool = False,
             rotary_inertia: bool = True) -> np.ndarray:
        """Element mass matrices, shape (ne, 12, 12), kg and kg m^2.

        Translational inertia ``rho t`` and rotary inertia ``rho t^3 / 12`` (0 with
        ``rotary_inertia=False``); consistent (2 x 2 Gauss) or lumped (row sum, diagonal).
        """
        rot = density * t**3 / 12 if rotary_inertia else 0.0
        dens = np.array([density * t, rot, rot])
        ne = xy.shape[0]
        me = np.zeros((ne, 12, 12))
        for r, s in GAUSS_2x2:
            _, det, _, n, _ = _jacobian(xy, r, s)
            nn = np.outer(n, n)                            # (4, 4)
            for k in range(3):
                me[:, k::3, k::3] += dens[k] * nn[None] * det[:, None, None]
        if lumped:
            d = me.sum(axis=2)
            me = np.zeros_like(me)
            idx = np.arange(12)
            me[:, idx, idx] = d
        return me


class Q4Membrane:
    """Bilinear plane-stress membrane, DOFs ``[u1, v1, u2, v2, ...]`` (8)."""

    ndof = 8

    @staticmethod
    def strain_B(xy: np.ndarray, r: float, s: float) -> tuple[np.ndarray, np.ndarray]:
        """Membrane strain matrix ``(eps_xx, eps_yy, gamma_xy) = B u_e``,
        shape (ne, 3, 8), and detJ (ne,)."""
        _, det, inv, _, dn = _jacobian(xy, r, s)
        dxy = np.einsum("eab,bk->eak", inv, dn)
        b = np.zeros((xy.shape[0], 3, 8))
        b[:, 0, 0::2] = dxy[:, 0]
        b[:, 1, 1::2] = dxy[:, 1]
        b[:, 2, 0::2] = dxy[:, 1]
        b[:, 2, 1::2] = dxy[:, 0]
        return b, det

    @classmethod
    def stiffness(cls, xy: np.ndarray, E: float, nu: float, t: float) -> np.ndarray:
        """Element stiffness, shape (ne, 8, 8), N/m."""
        dm = _plane_stress(E, nu) * t
        ke = np.zeros((xy.shape[0], 8, 8))
        for r, s in GAUSS_2x2:
            b, det = cls.strain_B(xy, r, s)
            ke += np.einsum("eai,ab,ebj->eij", b, dm, b) * det[:, None, None]
        return ke

    @staticmethod
    def mass(xy: np.ndarray, density: float, t: float, lumped: bool = False) -> np.ndarray:
        """Element mass, shape (ne, 8, 8), kg."""
        ne = xy.shape[0]
        me = np.zeros((ne, 8, 8))
        for r, s in GAUSS_2x2:
            _, det, _, n, _ = _jacobian(xy, r, s)
            nn = np.outer(n, n)
            for k in range(2):
                me[:, k::2, k::2] += density * t * nn[None] * det[:, None, None]
        if lumped:
            d = me.sum(axis=2)
            me = np.zeros_like(me)
            idx = np.arange(8)
            me[:, idx, idx] = d
        return me


# positions of the sub-element DOFs in the 24-DOF shell vector (u v w tx ty tz per node)
SHELL_MEMBRANE_DOFS = np.array([6 * a + k for a in range(4) for k in (0, 1)])
SHELL_PLATE_DOFS = np.array([6 * a + k for a in range(4) for k in (2, 3, 4)])
SHELL_DRILL_DOFS = np.array([6 * a + 5 for a in range(4)])
DRILL_FACTOR = 1e-4
HB_FACTOR = 0.1
DRILLING_MODELS = ("hughes-brezzi", "hughes-brezzi-2x2", "stabiliser")


def drilling_stiffness(xy: np.ndarray, G: float, t: float,
                       model: str = "hughes-brezzi") -> np.ndarray:
    """Drilling stiffness of flat-shell elements on the DOFs ``(u, v, theta_z)``.

    ``"hughes-brezzi"`` (default): the Hughes-Brezzi penalty
    ``gamma int (theta_z - omega)^2 dA``, ``gamma = HB_FACTOR G t`` (0.1 G t), that ties
    ``theta_z`` to the in-plane rotation ``omega = (dv/dx - du/dy) / 2``, sampled at the
    element centre (one point, so it does not lock), plus the stabiliser below for the
    element's non-constant ``theta_z`` patterns that one point does not see; the lowest
    drilling mode is then the element checkerboard at
    ``omega^2 = 48 DRILL_FACTOR G / (rho t^2)``, whatever the mesh. Frequencies do not
    depend on ``gamma`` in the limit (0.001-1 G t tested, docs/fem.md); 0.1 is the most
    accurate on coarse meshes. ``"hughes-brezzi-2x2"``: the penalty ``gamma = G t`` on
    2 x 2 Gauss points and no stabiliser, as in OpenSees' ``ShellMITC4`` (``G t`` is the
    smallest eigenvalue of its membrane tangent); it locks in girder decks (stiff
    torsional modes that converge slowly under refinement).
    ``"stabiliser"``: only ``DRILL_FACTOR * G t A (I - 1 1^T / 4)`` (no energy for a
    rigid rotation); ``theta_z`` is then free of the membrane, and smooth ``theta_z``
    fields have a stiffness that vanishes as ``h^2`` (spurious low drilling modes on
    fine meshes).

    Parameters
    ----------
    xy : ndarray, shape (ne, 4, 2)
        Corner coordinates, m, counter-clockwise.
    G : float
        Shear modulus, Pa.
    t : float
        Thickness, m.
    model : {"hughes-brezzi", "hughes-brezzi-2x2", "stabiliser"}

    Returns
    -------
    k : ndarray, shape (ne, 12, 12)
        On the DOFs ``[u1, v1, theta_z1, u2, v2, theta_z2, ...]``.
    """
    if model not in DRILLING_MODELS:
        raise ValueError(f"drilling must be one of {', '.join(DRILLING_MODELS)}; "
                         f"got {model!r}")
    ne = xy.shape[0]
    k = np.zeros((ne, 12, 12))
    if model != "hughes-brezzi-2x2":
        area = polygon_area(xy)
        iz = np.arange(2, 12, 3)
        k[:, iz[:, None], iz[None, :]] = ((DRILL_FACTOR * G * t * area)[:, None, None]
                                          * (np.eye(4) - 0.25))
    if model == "stabiliser":
        return k
    points, weight = ((GAUSS_2x2, 1.0) if model == "hughes-brezzi-2x2"
                      else (np.zeros((1, 2)), 4.0))
    for r, s in points:
        _, det, inv, n, dn = _jacobian(xy, r, s)
        dxy = np.einsum("eab,bk->eak", inv, dn)        # (ne, 2, 4): dN/dx, dN/dy
        b = np.zeros((ne, 12))                        # omega - theta_z = b . d
        b[:, 0::3] = -0.5 * dxy[:, 1]
        b[:, 1::3] = 0.5 * dxy[:, 0]
        b[:, 2::3] = -np.ravel(n)[None, :]
        gam = G * t * (1.0 if model == "hughes-brezzi-2x2" else HB_FACTOR)
        k += (gam * weight) * det[:, None, None] * b[:, :, None] * b[:, None, :]
    return k


def flat_shell(xy: np.ndarray, E: float, nu: float, t: float, density: float,
               lumped: bool = False, drilling: str = "hughes-brezzi",
               rotary_inertia: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Flat-shell element: MITC4 plate + Q4 membrane + drilling stiffness.

    The drilling rotation ``theta_z`` gets the stiffness of
    :func:`drilling_stiffness` (default: Hughes-Brezzi, one point, stabilised) and the
    rotary inertia ``rho t^3 / 12`` per unit area (``rotary_inertia=False``: none).

    Parameters
    ----------
    xy : ndarray, shape (ne, 4, 2)
        Corner coordinates, m, counter-clockwise, in the deck plane.
    E, nu, t, density : float
        Young's modulus (Pa), Poisson's ratio, thickness (m), density (kg/m^3).
    lumped : bool
        Lumped (diagonal) instead of consistent mass.
    drilling : {"hughes-brezzi", "hughes-brezzi-2x2", "stabiliser"}
        Drilling formulation, see :func:`drilling_stiffness`.
    rotary_inertia : bool
        Keep the rotary inertia of ``theta_x, theta_y, theta_z`` (False: translational
        mass only, as the lumped masses of OpenSees' shells).

    Returns
    -------
    ke, me : ndarray, shape (ne, 24, 24)
    """
    ne = xy.shape[0]
    ke = np.zeros((ne, 24, 24))
    me = np.zeros((ne, 24, 24))
    im, ip, idr = SHELL_MEMBRANE_DOFS, SHELL_PLATE_DOFS, SHELL_DRILL_DOFS
    ke[:, im[:, None], im[None, :]] = Q4Membrane.stiffness(xy, E, nu, t)
    ke[:, ip[:, None], ip[None, :]] = MITC4.stiffness(xy, E, nu, t)
    me[:, im[:, None], im[None, :]] = Q4Membrane.mass(xy, density, t, lumped)
    me[:, ip[:, None], ip[None, :]] = MITC4.mass(xy, density, t, lumped, rotary_inertia)
    iuvz = np.array([6 * a + k for a in range(4) for k in (0, 1, 5)])
    ke[:, iuvz[:, None], iuvz[None, :]] += drilling_stiffness(xy, E / (2 * (1 + nu)), t,
                                                              drilling)
    if rotary_inertia:
        me[:, idr, idr] = (density * t**3 / 12 * polygon_area(xy) / 4)[:, None]
    return ke, me


def polygon_area(xy: np.ndarray) -> np.ndarray:
    """Areas of quadrilaterals, shape (ne,), m^2 (shoelace formula)."""
    x, y = xy[..., 0], xy[..., 1]
    return 0.5 * np.sum(x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y, axis=1)
