"""The bridge contract shared by every deck model and every backend.

A bridge is a LINEAR finite-element model reduced to its free degrees of
freedom (supports already eliminated or represented by springs):

* ``M``, ``K``, ``C``: sparse ``(n_dof, n_dof)`` mass (kg, kg m^2), stiffness
  (N/m, N m/rad) and damping (N s/m) matrices, symmetric;
* a deck surface over which wheels run, described by :meth:`Bridge.deck_interpolation`:
  the vertical displacement (m, positive upwards) at a deck point ``(x, y)`` is
  ``N(x, y) @ u``, where ``N`` is a sparse row built from the element shape
  functions; the same row, transposed, distributes a vertical point force
  (N, positive upwards) to the nodal loads (consistent loads);
* ``x_start`` / ``x_end`` (m): the deck's longitudinal extent (vehicles travel
  in +x); ``y_min`` / ``y_max`` (m): its lateral extent (``-inf``/``inf`` for a
  beam, which has no width);
* optional :meth:`Bridge.moment_interpolation` for the bending moment (N m, sagging
  positive) at a deck section.

Backends only use this contract, so beams, plate decks, girder decks and
matrices imported from other FE programs all run on every backend that
supports their dimension.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from roadsurf.lru import lru_lookup

__all__ = ["Bridge", "check_damping_ratio", "default_output_points", "matrix_digest",
           "rayleigh_coefficients"]

#: Largest accepted damping ratio (exclusive): 1 is critical damping. Bridges have
#: 0.005-0.05; a value like 5.0 is a percentage typed as a ratio.
MAX_DAMPING_RATIO = 1.0


def check_damping_ratio(name: str, value: object) -> float:
    """``value`` as a damping ratio (fraction of critical) in ``[0, 1)``.

    Raises
    ------
    ValueError
        Not a real number (text and booleans included), NaN, negative, or >= 1
        (the message names ``name``, the value and the allowed range).
    """
    if isinstance(value, (bool, str)) or not isinstance(value, (int, float, np.number)):
        raise ValueError(f"{name} must be a number in [0, 1) (fraction of critical, "
                         f"0.02 = 2 %); got {value!r}")
    v = float(value)
    if not 0.0 <= v < MAX_DAMPING_RATIO:
        raise ValueError(f"{name} must be in [0, 1) (fraction of critical damping, "
                         f"0.02 = 2 %); got {value!r}")
    return v


def rayleigh_coefficients(f1: float, f2: float, zeta1: float, zeta2: float | None = None
                          ) -> tuple[float, float]:
    """Rayleigh coefficients ``(a0, a1)`` with ``C = a0 M + a1 K``.

    The modal damping ratio ``zeta(w) = a0 / (2 w) + a1 w / 2`` equals
    ``zeta1`` at ``f1`` and ``zeta2`` at ``f2`` (Hz).

    Parameters
    ----------
    f1, f2 : float
        Two distinct frequencies, Hz.
    zeta1, zeta2 : float
        Target damping ratios (``zeta2`` defaults to ``zeta1``).
    """
    if zeta2 is None:
        zeta2 = zeta1
    if not (f1 > 0 and f2 > 0 and f1 != f2):
        raise ValueError(f"f1 and f2 must be distinct positive frequencies (Hz); got {f1}, {f2}")
    zeta1 = check_damping_ratio("zeta1", zeta1)
    zeta2 = check_damping_ratio("zeta2", zeta2)
    w1, w2 = 2 * math.pi * f1, 2 * math.pi * f2
    a = np.array([[1 / (2 * w1), w1 / 2], [1 / (2 * w2), w2 / 2]])
    a0, a1 = np.linalg.solve(a, [zeta1, zeta2])
    return float(a0), float(a1)


@dataclass(eq=False)
class Bridge:
    """A linear FE bridge on its free DOFs (see the module docstring).

    Subclasses (beam, plate deck, girder deck, imported matrices) build the
    matrices and implement :meth:`deck_interpolation`; everything else is
    derived here.

    Attributes
    ----------
    M, K, C : scipy.sparse.csr_matrix, shape (n_dof, n_dof)
        Mass, stiffness and damping on the free DOFs.
    x_start, x_end : float
        Longitudinal extent of the deck, m.
    y_min, y_max : float
        Lateral extent of the deck, m (``-inf``/``inf`` for a beam).
    name : str
        Human-readable description.
    dimension : int
        1 for a beam (vertical plane only), 2 for a deck with width.
    """

    M: sp.csr_matrix
    K: sp.csr_matrix
    C: sp.csr_matrix
    x_start: float
    x_end: float
    y_min: float = -math.inf
    y_max: float = math.inf
    name: str = "bridge"
    dimension: int = 1

    @property
    def n_dof(self) -> int:
        """Number of free degrees of freedom."""
        return self.K.shape[0]

    @property
    def length(self) -> float:
        """Deck length ``x_end - x_start``, m."""
        return self.x_end - self.x_start

    # --- to be provided by subclasses ---------------------------------------
    def deck_interpolation(self, x: np.ndarray, y: np.ndarray) -> sp.csr_matrix:
        """Sparse interpolation rows for the vertical deck displacement.

        Parameters
        ----------
        x, y : ndarray, shape (m,)
            Deck points, m (``y`` is ignored by beams).

        Returns
        -------
        scipy.sparse.csr_matrix, shape (m, n_dof)
            Row ``i`` maps the DOF vector to the vertical displacement (m,
            positive up) at point ``i``; points off the deck give zero rows.
        """
        raise TypeError(f"{type(self).__name__} does not define a deck surface; subclasses "
                        "of Bridge implement deck_interpolation")

    def moment_interpolation(self, x: np.ndarray) -> sp.csr_matrix:
        """Sparse rows mapping the DOF vector to the bending moment (N m, sagging +)
        at sections ``x`` (m), shape (m, n_dof). Optional."""
        raise TypeError(f"{type(self).__name__} does not provide bending moments "
                        "(check Bridge.has_moments first)")

    @property
    def has_moments(self) -> bool:
        """Whether :meth:`moment_interpolation` is available."""
        return type(self).moment_interpolation is not Bridge.moment_interpolation

    # --- derived ---------------------------------------------------------------
    def eigen(self, k: int = 6) -> tuple[np.ndarray, np.ndarray]:
        """Lowest ``k`` natural frequencies and mass-normalised mode shapes.

        Shift-invert Lanczos (:func:`scipy.sparse.linalg.eigsh`, sigma = 0) for
        large models, dense :func:`scipy.linalg.eigh` for small ones. Results are cached
        per process by the CONTENT of ``K`` and ``M`` (a digest of their sparse arrays) and
        ``k`` (:func:`~vbi_backends.resources.lru_lookup`: at most 16 results and
        :data:`EIGEN_CACHE_BYTES`), so a study worker that rebuilds the same deck for
        every task, or calls this from the default time step and the modal basis, solves
        the eigenproblem once; a changed matrix is a different key. Copies are returned.

        Returns
        -------
        f_hz : ndarray, shape (k,)
            Natural frequencies, Hz, ascending.
        shapes : ndarray, shape (n_dof, k)
            Mode shapes with ``shapes.T @ M @ shapes = I``.
        """
        n = self.n_dof
        if not (isinstance(k, (int, np.integer)) and 1 <= k <= n):
            raise ValueError(f"k must be an integer in [1, {n}]; got {k!r}")
        key = (int(k), matrix_digest(self.K), matrix_digest(self.M))
        f, vec = lru_lookup(_EIGEN_CACHE, key, lambda: _eigen(self.K, self.M, int(k)),
                            nbytes=lambda fv: fv[0].nbytes + fv[1].nbytes,
                            max_bytes=EIGEN_CACHE_BYTES, max_items=_EIGEN_CACHE_SIZE)
        return f.copy(), vec.copy()

    def static(self, load: np.ndarray) -> np.ndarray:
        """Static displacement ``K^-1 load`` (m, rad) for a load vector (N, N m)
        of shape (n_dof,) or (n_dof, k)."""
        load = np.asarray(load, dtype=float)
        if load.shape[0] != self.n_dof:
            raise ValueError(f"load must have {self.n_dof} rows; got shape {load.shape}")
        return spla.splu(self.K.tocsc()).solve(load)

    def point_load(self, x: float, y: float = 0.0, force: float = 1.0) -> np.ndarray:
        """Consistent nodal load vector (N) of a vertical force ``force`` (N, up +)
        at deck point ``(x, y)`` (m)."""
        row = self.deck_interpolation(np.atleast_1d(float(x)), np.atleast_1d(float(y)))
        return np.asarray(row.T.toarray()).ravel() * force

    def with_rayleigh_damping(self, zeta: float | tuple[float, float] = 0.02,
                              modes: tuple[int, int] = (1, 2)) -> Bridge:
        """Set ``C`` to Rayleigh damping with ratio(s) ``zeta`` at two modes
        (1-based indices ``modes``, default the first two) and return ``self``."""
        z1, z2 = (zeta, zeta) if np.isscalar(zeta) else zeta
        f, _ = self.eigen(max(modes))
        a0, a1 = rayleigh_coefficients(f[modes[0] - 1], f[modes[1] - 1], z1, z2)
        self.C = (a0 * self.M + a1 * self.K).tocsr()
        return self


_EIGEN_CACHE: dict[tuple[int, str, str], tuple[np.ndarray, np.ndarray]] = {}
_EIGEN_CACHE_SIZE = 16
#: Memory budget of the per-process cache of :meth:`Bridge.eigen` results, bytes.
EIGEN_CACHE_BYTES = 512 * 2**20


def matrix_digest(a: sp.spmatrix) -> str:
    """Digest of a sparse matrix's content: shape, CSR structure and values.

    Equal digests mean equal matrices (up to a 128-bit BLAKE2b collision), whatever the
    object; used as a cache key for results derived from the matrix (modes, factors).

    Parameters
    ----------
    a : scipy.sparse matrix (or array), shape (n, m)

    Returns
    -------
    str
        32 hexadecimal characters.
    """
    c = sp.csr_matrix(a)
    c.sum_duplicates()
    h = hashlib.blake2b(digest_size=16)
    h.update(np.asarray(c.shape, dtype=np.int64).tobytes())
    for arr in (c.indptr.astype(np.int64), c.indices.astype(np.int64),
                c.data.astype(np.float64)):
        h.update(np.ascontiguousarray(arr).tobytes())
    return h.hexdigest()


def _eigen(K: sp.spmatrix, M: sp.spmatrix, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The uncached eigenproblem of :meth:`Bridge.eigen`."""
    n = K.shape[0]
    if n <= 400 or k >= n - 1:
        import scipy.linalg as sla
        try:
            lam, vec = sla.eigh(K.toarray(), M.toarray(), subset_by_index=[0, k - 1])
        except np.linalg.LinAlgError:
            # singular M (no rotary inertia, as lumped masses of imported models): the
            # pencil M x = mu K x with mu = 1 / lambda, largest mu first
            mu, vec = sla.eigh(M.toarray(), K.toarray(), subset_by_index=[n - k, n - 1])
            lam, vec = 1.0 / mu[::-1], vec[:, ::-1]
    else:
        # Fixed pseudo-random start vector: ARPACK's own random start depends on the
        # ARPACK calls made earlier in the process, so results (and the default time
        # step derived from them) would change in the last bits with the task order of
        # a study worker; studies must be bit-reproducible whatever the executor.
        v0 = np.random.default_rng(20131201).standard_normal(n)
        lam, vec = spla.eigsh(K.tocsc(), k=k, M=M.tocsc(), sigma=0.0, which="LM", v0=v0)
        order = np.argsort(lam)
        lam, vec = lam[order], vec[:, order]
    lam = np.clip(lam, 0.0, None)
    # normalise to unit modal mass
    mm = np.einsum("ij,ij->j", vec, M @ vec)
    vec = vec / np.sqrt(mm)
    return np.sqrt(lam) / (2 * math.pi), vec


def default_output_points(bridge: Any) -> list[tuple[float, float]]:
    """Deck points recorded by default: ``bridge.default_output_points()`` if the bridge
    defines it, else every ``bridge.midspans`` (beams) at y = 0, else the deck centre."""
    fn = getattr(bridge, "default_output_points", None)
    if callable(fn):
        return [(float(a), float(b)) for a, b in fn()]
    mids = getattr(bridge, "midspans", None)
    if mids is not None:
        return [(float(x), 0.0) for x in np.atleast_1d(mids)]
    y = 0.0 if bridge.y_min <= 0.0 <= bridge.y_max else 0.5 * (bridge.y_min + bridge.y_max)
    return [(0.5 * (bridge.x_start + bridge.x_end), y)]
