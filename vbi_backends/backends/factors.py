"""Factorisations of the bridge effective matrix ``Khat`` of the coupled solver.

The coupled time integrator (:mod:`vbi_backends.backends._solver`) factorises the
constant bridge effective matrix once and back-substitutes once per time step (for the
block of right-hand sides of a batch of crossings) and once per influence column. Three
factorisations are offered (option ``solver`` of ``coupled-fem``, argument ``solver`` of
:func:`~vbi_backends.backends._solver.solve_coupled`):

``"band"``
    Banded Cholesky after a reverse Cuthill-McKee renumbering
    (:func:`scipy.linalg.cholesky_banded`), back-substituted inside the numba time loop.
    Always available. Storage ``n (bw + 1)``: it grows like ``n^1.5`` on a deck mesh (the
    half-bandwidth ``bw`` grows with the mesh width), the back-substitution likewise.
``"superlu"``
    :func:`scipy.sparse.linalg.splu` with the minimum-degree ordering of ``A + A^T``
    (``MMD_AT_PLUS_A``, symmetric mode): a fill-reducing sparse LU, always available
    (scipy; COLAMD instead when the minimum degree fills more than the band). The time
    loop runs its stages from Python around the solve.
``"pardiso"``
    Intel MKL PARDISO, a supernodal sparse Cholesky (``mtype = 2``, real symmetric
    positive definite; METIS nested-dissection ordering) through ``pypardiso``: the
    optional extra ``pardiso`` (``pip install "roadsurf-vbi[pardiso]"``, which brings
    MKL as a wheel). MKL uses all cores by default (``MKL_NUM_THREADS`` sets it).
``"auto"`` (default)
    With the ``pardiso`` extra: ``"band"`` while its factor is small (``n (bw + 1) <=
    5e5``, decks up to ~3,000 DOF), else ``"pardiso"``. Without it: ``"band"`` up to
    ``n (bw + 1) = 4e6`` (~10,000 DOF), else ``"superlu"`` (:data:`AUTO_BAND_NNZ`; the
    crossovers measured in ``benchmarks/bench_scale.py``, RESULTS.md).

``solver`` may also be a sequence of names in order of preference: the first one that is
installed is used (``("pardiso", "superlu")`` allows the fallback; a single
``"pardiso"`` without the extra is refused with one line naming the extra).

Memory: every kind is checked before factorising against
:func:`vbi_backends.resources.memory_limit` (``VBI_MEMORY_LIMIT``) with
:func:`factor_estimate`. For the band the count is exact; for the sparse kinds the RCM
band ``n (bw + 1)`` is used as the estimate of the stored entries: an upper bound in
every measurement (PARDISO stored 0.14-0.58 of it, SuperLU 0.32-0.99, on slabs of 2k to
200k DOF; SuperLU switches to COLAMD when its first ordering fills more), not a theorem
for every mesh. It may refuse a deck whose sparse factor would fit. The factor's actual
entries are reported in the results' metadata (``factor_nnz``).

Factors are cached per process by the content of the matrix (:func:`cached`): the
crossings of a study cell (same deck, dt and alpha) factorise once per worker.
"""

from __future__ import annotations

import importlib.util
import weakref
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from roadsurf.lru import lru_lookup

from ..bridges.base import matrix_digest
from ..resources import ENV_VAR as MEMORY_ENV_VAR
from ..resources import memory_limit

__all__ = ["AUTO_BAND_NNZ", "COLUMN_BLOCK", "FACTOR_CACHE_BYTES", "SOLVERS", "Factor",
           "available_solvers", "band_cholesky", "band_order", "cached", "check_solver",
           "csr_arrays", "factor_estimate", "factorise", "resolve_solver"]

#: The factorisations, in the order "auto" considers the sparse ones.
SOLVERS = ("auto", "band", "pardiso", "superlu")
#: "auto" takes the band while ``n (bw + 1)`` is at most this, by the sparse kind it would
#: take otherwise (the measured crossovers: PARDISO was faster per step from the 4,168-DOF
#: girder deck, n (bw + 1) = 8.5e5, alone and in batches of 16; SuperLU only on larger
#: decks, and not in batches).
AUTO_BAND_NNZ = {"pardiso": 500_000, "superlu": 4_000_000}
#: Right-hand sides per block solve of the influence columns: SuperLU's multi-RHS solve
#: slows down on wide blocks (measured up to 4x per column
#: on wide blocks of a 31k-DOF deck).
COLUMN_BLOCK = {"band": 64, "superlu": 16, "pardiso": 64}
#: Budget of the per-process factor cache (bytes).
FACTOR_CACHE_BYTES = 256 * 2**20
#: The optional extra of each solver that needs one: (module, extra).
_EXTRAS = {"pardiso": ("pypardiso", "pardiso")}

#: PARDISO parameters (1-based ``iparm``): not the defaults (1), METIS nested dissection
#: (2), no iterative refinement (8: a Cholesky solve of an SPD matrix is accurate to
#: round-off; with the defaults' refinement a solve took 1.4-2.7x longer), report the
#: factor's nonzeros (18).
_PARDISO_IPARM = {1: 1, 2: 2, 8: 0, 18: -1}

_CACHE: dict[tuple[str, str], Any] = {}


def _nbytes(obj: Any) -> int:
    if isinstance(obj, Factor):
        return obj.nbytes
    return sum(x.nbytes for x in obj if isinstance(x, np.ndarray))


def cached(key: tuple[str, str], build: Callable[[], Any]) -> Any:
    """LRU cache of factors by matrix content (:data:`FACTOR_CACHE_BYTES` in total; a
    factor larger than that is not kept).

    Parameters
    ----------
    key : (str, str)
        A kind and :func:`~vbi_backends.bridges.base.matrix_digest` of the matrix.
    build : callable
        Computes the factor on a miss: a tuple of arrays (made read-only) or a
        :class:`Factor`.

    Returns
    -------
    The cached or newly built factor.
    """
    def read_only() -> Any:
        value = build()
        if isinstance(value, tuple):
            for arr in value:
                arr.setflags(write=False)
        return value

    return lru_lookup(_CACHE, key, read_only, nbytes=_nbytes, max_bytes=FACTOR_CACHE_BYTES)


def csr_arrays(a: sp.spmatrix) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``indptr, indices, data`` of ``a`` in csr form as int64, int64 and float64 arrays."""
    a = sp.csr_matrix(a)
    return (a.indptr.astype(np.int64), a.indices.astype(np.int64),
            a.data.astype(np.float64))


def _bandwidth(a: sp.spmatrix) -> int:
    c = sp.coo_matrix(a)
    return int(np.max(np.abs(c.row - c.col))) if c.nnz else 0


def band_order(a: sp.spmatrix) -> tuple[np.ndarray, int]:
    """The band renumbering of :func:`band_cholesky` and its half-bandwidth.

    Parameters
    ----------
    a : scipy.sparse matrix, shape (n, n), symmetric

    Returns
    -------
    perm : ndarray of int, shape (n,)
        Reverse Cuthill-McKee order (new index -> old) when it narrows the band of a
        matrix with half-bandwidth > 8, else the identity.
    bw : int
        The half-bandwidth of ``a[perm][:, perm]``.
    """
    a = sp.csr_matrix(a)
    perm = np.arange(a.shape[0])
    bw = _bandwidth(a)
    if bw > 8:
        from scipy.sparse.csgraph import reverse_cuthill_mckee

        pr = reverse_cuthill_mckee(a, symmetric_mode=True).astype(int)
        bw_r = _bandwidth(a[pr][:, pr])
        if bw_r < bw:
            perm, bw = pr, bw_r
    return perm, bw


def _band_factor(a: sp.spmatrix, perm: np.ndarray, bw: int) -> np.ndarray:
    """The LAPACK lower band factor of ``a[perm][:, perm]`` (half-bandwidth ``bw``)."""
    kp = sp.csr_matrix(a)[perm][:, perm].tocoo()
    low = kp.row >= kp.col
    ab = np.zeros((bw + 1, a.shape[0]))
    ab[kp.row[low] - kp.col[low], kp.col[low]] = kp.data[low]
    return sla.cholesky_banded(ab, lower=True, overwrite_ab=True)


def band_cholesky(a: sp.spmatrix) -> tuple[np.ndarray, np.ndarray]:
    """Banded Cholesky factor of a sparse symmetric positive definite matrix.

    Reverse Cuthill-McKee renumbering when it narrows the band (half-bandwidth > 8),
    then :func:`scipy.linalg.cholesky_banded`. Solve ``a x = b`` with
    ``x[perm] = cho_solve_banded((L, True), b[perm])``.

    Parameters
    ----------
    a : scipy.sparse matrix, shape (n, n)

    Returns
    -------
    perm : ndarray of int, shape (n,)
        The renumbering (new index -> old index).
    L : ndarray, shape (bw + 1, n)
        Lower band factor in LAPACK storage (half-bandwidth ``bw``).

    Raises
    ------
    numpy.linalg.LinAlgError
        ``a`` is not positive definite.

    Notes
    -----
    Cached per process by the content of ``a`` (:func:`cached`); the arrays are read-only.
    """
    def build() -> tuple[np.ndarray, np.ndarray]:
        perm, bw = band_order(a)
        return perm, _band_factor(a, perm, bw)

    return cached(("band_cholesky", matrix_digest(a)), build)


def factor_estimate(n: int, bandwidth: int, solver: str = "band") -> tuple[int, int]:
    """``(nnz, bytes)`` of the factorisation of an ``n x n`` matrix whose RCM
    half-bandwidth is ``bandwidth``.

    Parameters
    ----------
    n, bandwidth : int
        Size and RCM half-bandwidth.
    solver : {"band", "superlu", "pardiso"}
        ``"band"``: ``nnz = n (bw + 1)`` exactly; the peak memory is two band arrays while
        factorising plus the transposed copy the kernel reads (``3 * 8 * nnz`` bytes).
        Sparse kinds: ``nnz <= n (bw + 1)`` (module docstring: an upper bound on FE decks),
        stored with a 4-byte index per value and the solver's work arrays (``2 * 12 *
        nnz`` bytes).

    Returns
    -------
    nnz, bytes : int
    """
    nnz = int(n) * (int(bandwidth) + 1)
    return nnz, (3 * 8 if solver == "band" else 2 * 12) * nnz


def _check_memory(n: int, bw: int, kind: str) -> None:
    """Refuse, before factorising, a factor that cannot fit the memory limit."""
    nnz, need = factor_estimate(n, bw, kind)
    limit = memory_limit()
    if need > limit:
        what = ("its banded factor has nnz(L) =" if kind == "band" else
                f"its {kind} factor has nnz(L) <= (RCM band estimate)")
        raise ValueError(
            f"the deck is too large for the memory limit: {what} {nnz:,} (n = {n:,} DOFs "
            f"x (half-bandwidth {bw} + 1) after RCM) and needs {need / 1024**3:.3g} GiB; "
            f"the limit is {limit / 1024**3:.3g} GiB (set {MEMORY_ENV_VAR}, default half "
            f"the available memory): coarsen the mesh or use the modal backend")


def available_solvers() -> list[str]:
    """The factorisations installed here.

    Returns
    -------
    list of str
        ``"band"`` and ``"superlu"`` always; ``"pardiso"`` when ``pypardiso`` imports.
    """
    return [s for s in SOLVERS[1:]
            if s not in _EXTRAS or importlib.util.find_spec(_EXTRAS[s][0]) is not None]


def check_solver(solver: Any, what: str = "solver") -> list[str]:
    """Check a ``solver`` request.

    Parameters
    ----------
    solver : str or list or tuple of str
        A name of :data:`SOLVERS`, or a non-empty list or tuple of them.
    what : str
        How the error names the request (e.g. ``"option solver"``).

    Returns
    -------
    list of str
        The requested names, in order of preference.

    Raises
    ------
    ValueError
        Anything else, naming ``what`` and the allowed values.
    """
    names = [solver] if isinstance(solver, str) else solver
    if not isinstance(names, (list, tuple)) or not names or any(
            not isinstance(s, str) or s not in SOLVERS for s in names):
        raise ValueError(f"{what} must be one of {list(SOLVERS)} or a list of them in order "
                         f"of preference; got {solver!r}")
    return list(names)


def _requested(solver: str | Sequence[str]) -> str:
    """The first name of ``solver`` that is ``"auto"`` or installed (see
    :func:`resolve_solver`)."""
    names = check_solver(solver)
    have = available_solvers()
    for s in names:
        if s == "auto" or s in have:
            return s
    mod, extra = _EXTRAS[names[0]]
    raise ValueError(f"solver {names[0]!r} needs the optional extra {extra!r} (module {mod!r} "
                     f"is not installed): pip install \"roadsurf-vbi[{extra}]\", or allow a "
                     f"fallback with solver=[{names[0]!r}, 'superlu'] or solver='auto'")


def resolve_solver(solver: str | Sequence[str], n: int, bandwidth: int) -> str:
    """The factorisation to use for ``solver`` on a matrix of size ``n`` and RCM
    half-bandwidth ``bandwidth``.

    Parameters
    ----------
    solver : str or sequence of str
        A name of :data:`SOLVERS`, or names in order of preference (the first installed
        one is taken).
    n, bandwidth : int

    Returns
    -------
    str
        ``"band"``, ``"superlu"`` or ``"pardiso"``.

    Raises
    ------
    ValueError
        An unknown name, or no requested solver installed (one line naming the extra and
        how to install it).
    """
    s = _requested(solver)
    if s != "auto":
        return s
    band = n * (bandwidth + 1)
    if "pardiso" in available_solvers():
        return "band" if band <= AUTO_BAND_NNZ["pardiso"] else "pardiso"
    return "band" if band <= AUTO_BAND_NNZ["superlu"] else "superlu"


class Factor:
    """``Khat`` factorised once, for the coupled solver.

    Attributes
    ----------
    kind : str
        ``"band"``, ``"superlu"`` or ``"pardiso"``.
    perm, inv : ndarray of int, shape (n,)
        The DOF order the solver works in (new -> old, old -> new): the RCM order for the
        band (the time loop runs in it), the identity for the sparse kinds (they order
        internally).
    LT : ndarray, shape (n, bw + 1)
        The band factor transposed (``LT[k, d] = L[k + d, k]``, C order) for the numba
        kernel; a (1, 1) placeholder for the sparse kinds.
    bandwidth : int
        The RCM half-bandwidth (of the band factor, or of the estimate).
    nnz : int
        Entries stored by the factor (``n (bw + 1)``; L + U for SuperLU; L for PARDISO).
    """

    def __init__(self, kind: str, perm: np.ndarray, bandwidth: int, LT: np.ndarray,
                 nnz: int, solve: Callable[[np.ndarray], np.ndarray] | None = None,
                 nbytes: int = 0) -> None:
        self.kind, self.perm, self.bandwidth, self.LT, self.nnz = (kind, perm, bandwidth,
                                                                   LT, int(nnz))
        self.inv = np.empty(perm.size, dtype=int)
        self.inv[perm] = np.arange(perm.size)
        self._solve = solve
        self.nbytes = int(nbytes) + LT.nbytes + 2 * perm.nbytes

    @property
    def n(self) -> int:
        """The matrix size (DOFs)."""
        return self.perm.size

    def solve(self, B: np.ndarray, k0: int = 0) -> None:
        """Overwrite ``B`` (n, m), C order, in the factor's DOF order, with ``Khat^-1 B``
        (``k0``: for the band, the rows before it are zero)."""
        if self.kind == "band":
            from . import _solver_kernel

            _solver_kernel.band_solve_multi(self.LT, B, k0)
        else:
            B[:] = self._solve(B)

    def solve_original(self, b: np.ndarray) -> np.ndarray:
        """``Khat^-1 b`` for ``b`` (n,) or (n, m) in the ORIGINAL DOF order (a new array)."""
        B = np.ascontiguousarray(np.asarray(b, dtype=float).reshape(self.n, -1)[self.perm])
        self.solve(B)
        x = np.empty_like(B)
        x[self.perm] = B
        return x.reshape(np.shape(b))

    def permute(self, a: sp.spmatrix) -> sp.csr_matrix:
        """``a`` (n, n) in the factor's order."""
        return sp.csr_matrix(a)[self.perm][:, self.perm].tocsr()

    def permute_columns(self, a: sp.spmatrix) -> sp.csr_matrix:
        """Row operators (m, n) with columns in the factor's order."""
        a = a.tocoo()
        return sp.csr_matrix((a.data, (a.row, self.inv[a.col])), shape=a.shape)

    def kernel_csr(self, square: Sequence[sp.spmatrix],
                   rows: Sequence[sp.spmatrix]) -> tuple[np.ndarray, ...]:
        """The matrices of a time loop in the factor's order, as the numba kernel takes
        them: the csr arrays ``indptr, indices, data`` (int64, int64, float64) of each
        matrix of ``square`` (n, n; rows and columns permuted, :meth:`permute`), then of
        each row operator of ``rows`` (m, n; columns permuted, :meth:`permute_columns`),
        flattened in that order (``3 (len(square) + len(rows))`` arrays)."""
        mats = [self.permute(a) for a in square] + [self.permute_columns(a) for a in rows]
        return tuple(arr for a in mats for arr in csr_arrays(a))

    def columns(self, dofs: np.ndarray, block: int | None = None) -> np.ndarray:
        """``Khat^-1 e_k`` for the (factor-order) DOFs ``dofs``: shape (len(dofs), n), in
        blocks of ``block`` right-hand sides (one pass over the factor per block; default
        :data:`COLUMN_BLOCK` of the kind)."""
        block = block or COLUMN_BLOCK[self.kind]
        out = np.empty((dofs.size, self.n))
        for c0 in range(0, dofs.size, block):
            cols = dofs[c0:c0 + block]
            e = np.zeros((self.n, cols.size))
            e[cols, np.arange(cols.size)] = 1.0
            self.solve(e, int(cols.min()))
            out[c0:c0 + cols.size] = e.T
        return out


def _band(khat: sp.csr_matrix, perm: np.ndarray, bw: int) -> Factor:
    L = _band_factor(khat, perm, bw)
    LT = np.ascontiguousarray(L.T)
    del L
    return Factor("band", perm, bw, LT, khat.shape[0] * (bw + 1))


def _superlu(khat: sp.csr_matrix, bw: int) -> Factor:
    """SuperLU with the minimum-degree ordering of ``A + A^T`` (symmetric mode); if that
    fills more than the band would (it did on a girder deck: 7.3e6 entries against 1.6e6
    with COLAMD), again with COLAMD, keeping the sparser one."""
    a = sp.csc_matrix(khat)
    lu = spla.splu(a, permc_spec="MMD_AT_PLUS_A", options={"SymmetricMode": True})
    nnz = lu.L.nnz + lu.U.nnz
    if nnz > khat.shape[0] * (bw + 1):
        lu2 = spla.splu(a, permc_spec="COLAMD")
        if lu2.L.nnz + lu2.U.nnz < nnz:
            lu, nnz = lu2, lu2.L.nnz + lu2.U.nnz
    return Factor("superlu", np.arange(khat.shape[0]), bw, np.zeros((1, 1)), nnz,
                  lu.solve, 12 * nnz)


def _pardiso(khat: sp.csr_matrix, bw: int) -> Factor:
    import pypardiso

    upper = sp.triu(khat, format="csr")
    upper.sort_indices()
    ps = pypardiso.PyPardisoSolver(mtype=2)   # real symmetric positive definite
    for i, v in _PARDISO_IPARM.items():
        ps.set_iparm(i, v)
    try:
        ps.factorize(upper)
    except pypardiso.pardiso_wrapper.PyPardisoError as exc:   # e.g. -4: zero pivot
        ps.free_memory(everything=True)
        raise RuntimeError(str(exc)) from None
    nnz = int(ps.get_iparm(18))   # iparm(18): nonzeros in the factor (1-based numbering)
    solve = _pardiso_solve_phase(ps, upper)

    fac = Factor("pardiso", np.arange(khat.shape[0]), bw, np.zeros((1, 1)), nnz, solve,
                 12 * nnz)
    weakref.finalize(fac, ps.free_memory, True)   # MKL's memory, when the factor is dropped
    return fac


def _pardiso_solve_phase(ps: Any, upper: sp.csr_matrix) -> Callable[[np.ndarray], np.ndarray]:
    """The back-substitution (PARDISO phase 33) of the factor held by ``ps``.

    ``pypardiso``'s ``solve`` converts the indices to 1-based int32, compares the matrix
    with its stored copy and copies the right-hand sides on every call: ~20 % of a
    16-column solve of a 4k-DOF girder deck, per time step. Here the indices are converted
    once and MKL's ``pardiso`` (``ps.libmkl``) is called with the solver's own handle and
    parameters (``ps.pt``, ``ps.iparm``): the same computation, the same result. If those
    attributes are missing (another pypardiso version), ``ps.solve``.
    """
    import ctypes

    fn = getattr(getattr(ps, "libmkl", None), "pardiso", None)
    if fn is None or not all(hasattr(ps, a) for a in ("pt", "iparm", "perm", "mtype")):
        return lambda B: ps.solve(upper, B)
    i32 = ctypes.c_int32
    p32 = ctypes.POINTER(i32)
    ia = (upper.indptr + 1).astype(np.int32)
    ja = (upper.indices + 1).astype(np.int32)
    data = np.ascontiguousarray(upper.data, dtype=np.float64)
    ps.set_iparm(12, 0)   # solve with the matrix as stored (CSR), as ps.solve would
    ptrs = (ps.pt.ctypes.data_as(ctypes.POINTER(ctypes.c_int64)), data.ctypes.data_as(
        ctypes.c_void_p), ia.ctypes.data_as(p32), ja.ctypes.data_as(p32),
        ps.perm.ctypes.data_as(p32), ps.iparm.ctypes.data_as(p32))
    one, mtype, phase, n, msg = i32(1), i32(ps.mtype), i32(33), i32(upper.shape[0]), i32(0)

    def solve(B: np.ndarray) -> np.ndarray:
        b = np.asfortranarray(B, dtype=np.float64)   # one right-hand side per column
        x = np.empty_like(b, order="F")
        err = i32(0)
        pt, a, pia, pja, perm, iparm = ptrs
        fn(pt, ctypes.byref(one), ctypes.byref(one), ctypes.byref(mtype), ctypes.byref(phase),
           ctypes.byref(n), a, pia, pja, perm, ctypes.byref(i32(b.shape[1] if b.ndim > 1 else 1)),
           iparm, ctypes.byref(msg), b.ctypes.data_as(ctypes.c_void_p),
           x.ctypes.data_as(ctypes.c_void_p), ctypes.byref(err))
        if err.value != 0:
            raise RuntimeError(f"PARDISO back-substitution failed (error {err.value})")
        _ = (ia, ja, data)   # the arrays behind the pointers live as long as this closure
        return x

    return solve


def factorise(khat: sp.spmatrix, solver: str | Sequence[str] = "auto",
              name: str = "the bridge effective matrix") -> Factor:
    """Factorise ``khat`` (symmetric positive definite) with ``solver`` after checking its
    memory (module docstring); cached by content.

    Parameters
    ----------
    khat : scipy.sparse matrix, shape (n, n)
    solver : str or sequence of str
        A name of :data:`SOLVERS` or names in order of preference.
    name : str
        What ``khat`` is, for the error message.

    Returns
    -------
    Factor

    Raises
    ------
    ValueError
        Unknown or unavailable solver; a factor over the memory limit; ``khat`` not
        positive definite.
    """
    khat = sp.csr_matrix(khat)
    request = _requested(solver)   # refuses a missing extra before any work

    def build() -> Factor:
        perm, bw = band_order(khat)
        kind = resolve_solver(request, khat.shape[0], bw)
        _check_memory(khat.shape[0], bw, kind)
        try:
            if kind == "band":
                return _band(khat, perm, bw)
            return _superlu(khat, bw) if kind == "superlu" else _pardiso(khat, bw)
        except (np.linalg.LinAlgError, RuntimeError) as exc:
            raise ValueError(f"{name} is not positive definite: check that M is positive "
                             "definite and K, C are positive semi-definite "
                             f"({type(exc).__name__}: {exc})") from None

    return cached((f"factor:{request}", matrix_digest(khat)), build)
