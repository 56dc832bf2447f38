"""Bridge.eigen is cached by matrix content: same answers, never stale."""

from __future__ import annotations

import math

import numpy as np
import pytest

import vbi_backends as vbi
from vbi_backends.bridges import base


def _beam(n_elements: int = 60):
    return vbi.bridges.beam(spans=[25.0], EI=4.865e10, mass_per_length=18358.0,
                            n_elements=n_elements)


def test_cached_eigen_equals_the_uncached_solve_and_is_a_copy():
    br = _beam()
    f1, v1 = br.eigen(4)
    f_ref, v_ref = base._eigen(br.K, br.M, 4)
    # contract (one machine): the cache returns what the same solve returns, bit for bit
    np.testing.assert_array_equal(f1, f_ref)
    np.testing.assert_array_equal(v1, v_ref)
    f1[0] = -1.0                       # the caller may scribble on the result
    f2, _ = _beam().eigen(4)           # a NEW object with the same matrices hits the cache
    assert f2[0] == f_ref[0]
    # closed form of the first mode: pi/(2 L^2) sqrt(EI/m) (discretisation error O(h^4))
    assert f2[0] == pytest.approx(math.pi / (2 * 25.0**2) * math.sqrt(4.865e10 / 18358.0),
                                  rel=1e-6)


def test_a_changed_matrix_is_a_different_key():
    br = _beam()
    f1, _ = br.eigen(2)
    br.K = (4.0 * br.K).tocsr()        # four times stiffer: frequencies double
    f2, _ = br.eigen(2)
    np.testing.assert_allclose(f2, 2.0 * f1, rtol=1e-10)
    br.K.data *= 0.25                  # in-place edit back: the digest sees the content
    f3, _ = br.eigen(2)
    np.testing.assert_allclose(f3, f1, rtol=1e-12)


def test_matrix_digest_tracks_content_not_identity():
    br = _beam(10)
    assert base.matrix_digest(br.K) == base.matrix_digest(br.K.copy())
    assert base.matrix_digest(br.K) != base.matrix_digest(br.M)


def test_band_factor_is_cached_by_content_read_only_and_solves():
    import scipy.linalg as sla
    import scipy.sparse.linalg as spla

    from vbi_backends.backends.factors import band_cholesky

    br = _beam(40)
    a = (br.K + 1e4 * br.M).tocsr()
    perm, L = band_cholesky(a)
    perm2, L2 = band_cholesky(a.copy())          # same content, other object: cache hit
    assert L2 is L and perm2 is perm
    assert not L.flags.writeable and not perm.flags.writeable
    b = np.random.default_rng(3).standard_normal(a.shape[0])
    x = np.empty_like(b)
    x[perm] = sla.cho_solve_banded((L, True), b[perm])
    np.testing.assert_allclose(x, spla.spsolve(a.tocsc(), b), rtol=1e-9)
    _, L3 = band_cholesky((2.0 * a).tocsr())     # other content: another factor
    np.testing.assert_allclose(L3, np.sqrt(2.0) * L, rtol=1e-12)


def test_lru_lookup_keeps_the_recent_within_its_budget():
    # the one cache policy of factors and roads: least recently used out, bytes and count
    import numpy as np

    from roadsurf.lru import lru_lookup

    cache: dict = {}
    built = []

    def get(key, size, **kw):
        def build():
            built.append(key)
            return np.zeros(size // 8)
        return lru_lookup(cache, key, build, nbytes=lambda a: a.nbytes,
                          max_bytes=kw.get("max_bytes", 100), max_items=kw.get("max_items"))

    a = get("a", 40)
    assert get("a", 40) is a and built == ["a"]          # a hit builds nothing
    get("b", 40)
    get("a", 40)                                         # "a" is now the most recent
    get("c", 40)                                         # 120 > 100 bytes: "b" goes
    assert list(cache) == ["a", "c"] and built == ["a", "b", "c"]
    big = get("big", 800)                 # larger than the budget: not kept, evicts nothing
    assert big.nbytes == 800 and list(cache) == ["a", "c"]
    get("d", 8, max_items=2)
    assert list(cache) == ["c", "d"]
