"""Helpers shared by the benchmark scripts (run by hand; not a test module).

Each script owns one section of ``benchmarks/RESULTS.md`` between its own
HTML-comment markers and replaces only that section on every run.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from pathlib import Path

RESULTS = Path(__file__).with_name("RESULTS.md")
HEADER = "# Benchmarks\n\nEach script in `benchmarks/` replaces its own section below.\n"


def best(fn: Callable[[], object], repeat: int) -> tuple[float, float]:
    """(best, median) wall time of ``fn()`` over ``repeat`` runs, s."""
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return min(ts), statistics.median(ts)


def replace_section(start: str, end: str, block: str, path: Path = RESULTS) -> None:
    """Put ``block`` (which starts with ``start`` and ends with ``end``) into ``path``,
    replacing the old block between the same markers, or appending it."""
    old = path.read_text() if path.exists() else HEADER
    if start in old and end in old:
        new = old[:old.index(start)] + block.rstrip("\n") + old[old.index(end) + len(end):]
    else:
        new = old.rstrip("\n") + "\n\n" + block.rstrip("\n") + "\n"
    path.write_text(new)
