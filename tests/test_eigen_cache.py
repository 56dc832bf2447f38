"""The per-process cache of ``Bridge.eigen`` follows the one cache policy (LRU)."""

from __future__ import annotations

import numpy as np

from vbi_backends.bridges import base
from vbi_backends.bridges.beam import beam


def test_eigen_cache_keeps_the_recently_used_result(monkeypatch):
    monkeypatch.setattr(base, "_EIGEN_CACHE", {})
    br = beam(spans=[20.0], EI=4.0e10, mass_per_length=15000.0, n_elements=12)
    size = base._EIGEN_CACHE_SIZE
    for k in range(1, size + 1):
        br.eigen(k)
    f1, _ = br.eigen(1)                     # a hit: now the most recently used
    br.eigen(size + 1)                      # one more: evicts the least recently used
    ks = [key[0] for key in base._EIGEN_CACHE]
    assert len(ks) == size
    assert 1 in ks and 2 not in ks
    f1b, _ = br.eigen(1)
    assert np.array_equal(f1, f1b)          # the same cached result (copies)


def test_eigen_cache_respects_its_byte_budget(monkeypatch):
    monkeypatch.setattr(base, "_EIGEN_CACHE", {})
    br = beam(spans=[20.0], EI=4.0e10, mass_per_length=15000.0, n_elements=12)
    monkeypatch.setattr(base, "EIGEN_CACHE_BYTES", 8 * br.n_dof * 3)  # < one k=3 result
    br.eigen(3)
    assert base._EIGEN_CACHE == {}
