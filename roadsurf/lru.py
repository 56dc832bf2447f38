"""The per-process cache policy of results that are expensive to rebuild and large.

:func:`lru_lookup`: least recently used first out, bounded in bytes (and optionally in
entries). roadsurf's strip factors (:func:`roadsurf.surface_strip`) and vbi_backends'
factors, eigen-solutions, reduced bridges, roads and plans use it
(:mod:`vbi_backends.resources` lists them).
"""

from __future__ import annotations

from collections.abc import Callable, Hashable
from typing import Any

__all__ = ["lru_lookup"]


def lru_lookup(cache: dict[Any, Any], key: Hashable, build: Callable[[], Any], *,
               nbytes: Callable[[Any], int], max_bytes: int,
               max_items: int | None = None) -> Any:
    """The value of ``key`` in the LRU ``cache``, built on a miss.

    Parameters
    ----------
    cache : dict
        The cache, least recently used first (updated in place).
    key : hashable
        An immutable value (numbers, strings, bytes, tuples of them): a key whose hash
        changed while cached could no longer be found or evicted. Take a snapshot of
        a mutable object (:meth:`roadsurf.RoadPSD.state_key`, a matrix digest).
    build : callable
        ``build() -> value`` on a miss (never ``None``).
    nbytes : callable
        ``nbytes(value) -> int``, the memory a value holds, bytes.
    max_bytes : int
        Budget of the whole cache, bytes: the least recently used values are dropped
        beyond it; a value larger than it is returned but not kept (and evicts nothing).
    max_items : int, optional
        At most this many values.

    Returns
    -------
    The cached or newly built value.
    """
    hit = cache.pop(key, None)
    if hit is None:
        hit = build()
    if nbytes(hit) > max_bytes:   # never kept, and it does not flush the others
        return hit
    cache[key] = hit   # most recently used last
    while len(cache) > 1 and ((max_items is not None and len(cache) > max_items)
                              or sum(nbytes(v) for v in cache.values()) > max_bytes):
        cache.pop(next(iter(cache)))
    return hit
