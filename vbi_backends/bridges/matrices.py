"""Bring your own bridge: mass/stiffness(/damping) matrices from another FE program.

:func:`from_matrices` takes sparse matrices (or Matrix Market ``.mtx`` files, as
exported by e.g. Abaqus ``*MATRIX GENERATE``/ANSYS ``HBMAT`` after conversion,
SAP2000, OpenSees) already reduced to the free DOFs, plus the plan
coordinates of the deck nodes and the row number of each deck node's
VERTICAL DOF. The deck surface is the piecewise-linear interpolation of
those vertical DOFs: a Delaunay triangulation of the deck nodes for a deck
with width (``dimension = 2``), or linear interpolation along ``x`` when all
deck nodes lie on one line (a beam, ``dimension = 1``). Rotational DOFs
are not used by the interpolation, so a beam model needs enough deck nodes
(the element length sets the accuracy of the wheel-force distribution).
"""

from __future__ import annotations

import math
import os
import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .base import Bridge

__all__ = ["MatrixBridge", "from_matrices"]


def _read(name: str, value) -> sp.csr_matrix:
    if isinstance(value, (str, os.PathLike)):
        import scipy.io
        try:
            value = scipy.io.mmread(os.fspath(value))
        except (OSError, ValueError) as exc:
            raise ValueError(f"{name}: cannot read Matrix Market file {value!r}: {exc}") from None
    try:
        mat = sp.csr_matrix(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a square matrix or a .mtx path; got "
                         f"{type(value).__name__}") from None
    if mat.ndim != 2 or mat.shape[0] != mat.shape[1]:
        raise ValueError(f"{name} must be square; got shape {mat.shape}")
    if not np.all(np.isfinite(mat.data)):
        raise ValueError(f"{name} contains non-finite entries")
    return mat


def _check_symmetric(name: str, mat: sp.csr_matrix, rtol: float = 1e-8) -> None:
    scale = abs(mat).max() if mat.nnz else 0.0
    if scale == 0.0:
        return
    asym = abs(mat - mat.T).max()
    if asym > rtol * scale:
        raise ValueError(f"{name} must be symmetric: max |{name} - {name}^T| = {asym:.3g} "
                         f"> {rtol:g} * max |{name}| = {rtol * scale:.3g}")


def _check_mass(mat: sp.csr_matrix) -> None:
    d = mat.diagonal()
    if np.any(d < 0):
        i = int(np.flatnonzero(d < 0)[0])
        raise ValueError(f"M must be positive (semi-)definite; diagonal entry M[{i},{i}] = "
                         f"{d[i]:.4g} < 0")
    if not np.any(d > 0):
        raise ValueError("M must be positive (semi-)definite; its diagonal is all zero")
    # LDL^T pivots of M + delta I (no row pivoting, symmetric mode) must be positive
    delta = 1e-9 * float(d.max())
    lu = spla.splu((mat + delta * sp.eye(mat.shape[0])).tocsc(), permc_spec="MMD_AT_PLUS_A",
                   diag_pivot_thresh=0.0, options=dict(SymmetricMode=True))
    piv = lu.U.diagonal()
    if np.any(piv <= 0):
        raise ValueError(f"M must be positive (semi-)definite; its factorisation has "
                         f"{int(np.sum(piv <= 0))} non-positive pivot(s) (min {piv.min():.4g})")


@dataclass(eq=False)
class MatrixBridge(Bridge):
    """A bridge given by its matrices (see :func:`from_matrices`).

    Extra attributes
    ----------------
    coordinates : ndarray, shape (n_deck, 2)
        Plan coordinates ``(x, y)`` of the deck nodes, m.
    deck_dofs : ndarray of int, shape (n_deck,)
        Row of the vertical DOF of every deck node (0-based).
    """

    coordinates: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    deck_dofs: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    _tri: object = None

    def deck_interpolation(self, x: np.ndarray, y: np.ndarray) -> sp.csr_matrix:
        """Sparse rows (m, n_dof): linear interpolation of the vertical deck DOFs
        (triangles for a 2D deck, segments along ``x`` for a line of nodes).
        Points off the deck give zero rows."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        y = np.broadcast_to(np.atleast_1d(np.asarray(y, dtype=float)), x.shape)
        m = x.size
        if self.dimension == 1:
            xs = self.coordinates[:, 0]
            order = np.argsort(xs)
            xs, dofs = xs[order], self.deck_dofs[order]
            inside = (x >= xs[0] - 1e-9) & (x <= xs[-1] + 1e-9)
            k = np.clip(np.searchsorted(xs, x, side="right") - 1, 0, xs.size - 2)
            w1 = np.clip((x - xs[k]) / (xs[k + 1] - xs[k]), 0, 1)
            cols = np.stack([dofs[k], dofs[k + 1]], axis=1)
            vals = np.stack([1 - w1, w1], axis=1) * inside[:, None]
        else:
            tri = self._tri
            simplex = tri.find_simplex(np.stack([x, y], axis=1))
            inside = simplex >= 0
            s = np.where(inside, simplex, 0)
            tr = tri.transform[s]                              # (m, 3, 2)
            b = np.einsum("mij,mj->mi", tr[:, :2], np.stack([x, y], axis=1) - tr[:, 2])
            bary = np.concatenate([b, 1 - b.sum(axis=1, keepdims=True)], axis=1)
            cols = self.deck_dofs[tri.simplices[s]]
            vals = bary * inside[:, None]
        rows = np.broadcast_to(np.arange(m)[:, None], cols.shape)
        keep = (vals != 0) & (cols >= 0)
        return sp.csr_matrix((vals[keep], (rows[keep], cols[keep])), shape=(m, self.n_dof))


def from_matrices(M, K, C=None, coordinates=None, deck_dofs=None, *, name: str = "imported",
                  symmetry_rtol: float = 1e-8) -> MatrixBridge:
    """A :class:`~vbi_backends.bridges.base.Bridge` from user matrices.

    Parameters
    ----------
    M, K : sparse matrix, ndarray or path to a ``.mtx`` file
        Mass (kg, kg m^2) and stiffness (N/m, N m/rad) on the free DOFs,
        shape (n, n), symmetric; ``M`` positive (semi-)definite (zero masses on
        rotational DOFs, as in lumped-mass exports, are accepted).
    C : same, optional
        Damping (N s/m), shape (n, n); default zero (add Rayleigh damping with
        :meth:`~vbi_backends.bridges.base.Bridge.with_rayleigh_damping`).
    coordinates : array_like, shape (n_deck, 2) or (n_deck,)
        Plan coordinates ``(x, y)`` of the deck nodes, m (``y`` lateral, + left,
        centred on the carriageway); a 1D array gives ``x`` only (a beam).
    deck_dofs : array_like of int, shape (n_deck,)
        0-based row of each deck node's vertical DOF (positive upwards; negate
        the matrices' rows/columns first if your program's axis points down);
        ``-1`` for a deck node whose vertical DOF is restrained (a support: it
        shapes the deck surface but its displacement is zero).
    name : str
    symmetry_rtol : float
        Tolerance of the symmetry check, relative to the largest entry.

    Returns
    -------
    MatrixBridge

    Raises
    ------
    ValueError
        Inconsistent sizes, non-symmetric matrices, a mass matrix with a
        negative diagonal or a non-positive pivot, bad DOF numbers, duplicate
        deck nodes.
    """
    Mm, Km = _read("M", M), _read("K", K)
    n = Km.shape[0]
    if Mm.shape != Km.shape:
        raise ValueError(f"M and K must have the same shape; got M {Mm.shape}, K {Km.shape}")
    Cm = sp.csr_matrix((n, n)) if C is None else _read("C", C)
    if Cm.shape != Km.shape:
        raise ValueError(f"C must have the shape of K {Km.shape}; got {Cm.shape}")
    for nm, mat in (("M", Mm), ("K", Km), ("C", Cm)):
        _check_symmetric(nm, mat, symmetry_rtol)
    _check_mass(Mm)
    if np.any(Km.diagonal() <= 0):
        i = int(np.flatnonzero(Km.diagonal() <= 0)[0])
        warnings.warn(f"K[{i},{i}] = {Km.diagonal()[i]:.4g} <= 0: is DOF {i} restrained?",
                      stacklevel=2)
    if coordinates is None or deck_dofs is None:
        raise ValueError("coordinates and deck_dofs are required to define the deck surface")
    coords = np.asarray(coordinates, dtype=float)
    if coords.ndim == 1:
        coords = np.stack([coords, np.zeros_like(coords)], axis=1)
    if coords.ndim != 2 or coords.shape[1] != 2 or not np.all(np.isfinite(coords)):
        raise ValueError(f"coordinates must be finite, shape (n_deck, 2); got {coords.shape}")
    dofs = np.asarray(deck_dofs)
    if dofs.shape != (coords.shape[0],) or not np.issubdtype(dofs.dtype, np.integer):
        raise ValueError(f"deck_dofs must be integers, shape ({coords.shape[0]},) to match "
                         f"coordinates; got shape {dofs.shape}, dtype {dofs.dtype}")
    if dofs.size < 2 or dofs.min() < -1 or dofs.max() >= n or not np.any(dofs >= 0):
        raise ValueError(f"deck_dofs must be DOF numbers in [0, {n - 1}] (or -1 for a "
                         f"restrained node), at least 2 nodes; got range "
                         f"[{dofs.min()}, {dofs.max()}]")
    if np.unique(dofs[dofs >= 0]).size != int(np.sum(dofs >= 0)):
        raise ValueError("deck_dofs contains duplicate DOF numbers")
    if np.unique(coords, axis=0).shape[0] != coords.shape[0]:
        raise ValueError("coordinates contains duplicate deck nodes")
    flat = np.ptp(coords[:, 1]) <= 1e-9 * max(np.ptp(coords[:, 0]), 1.0)
    br = MatrixBridge(M=Mm, K=Km, C=Cm, x_start=float(coords[:, 0].min()),
                      x_end=float(coords[:, 0].max()),
                      y_min=-math.inf if flat else float(coords[:, 1].min()),
                      y_max=math.inf if flat else float(coords[:, 1].max()),
                      name=name, dimension=1 if flat else 2, coordinates=coords,
                      deck_dofs=dofs.astype(int))
    if not flat:
        from scipy.spatial import Delaunay
        br._tri = Delaunay(coords)
    return br
