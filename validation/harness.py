"""Validation harness: case registry, outcomes, figures and timing.

A *case* is a function ``fn(ctx) -> Outcome`` registered with :func:`case`. It
checks one model against a reference (a closed form or an independent code)
and returns the measured error, the tolerance it must meet (with where the
tolerance comes from) and a figure. :func:`run_case` runs it and records:

* ``pass`` / ``fail`` from ``error <= tolerance`` (or the case's own verdict);
* ``not run`` when a dependency is missing: the case raises :class:`NotRun`
  (or an :class:`ImportError` / :class:`AttributeError` from a module that has
  not landed yet), with the reason;
* ``error`` when the case itself crashed (the exception is reported, never
  hidden).

Nothing in a report is typed by hand: every number comes from an Outcome.
"""

from __future__ import annotations

import importlib
import math
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["CASES", "Case", "CaseResult", "Context", "NotRun", "Outcome", "case", "require",
           "run_case"]


class NotRun(Exception):
    """Raised by a case whose dependency is not available (the message is the reason)."""


def require(module: str, attr: str | None = None) -> Any:
    """Import ``module`` (and get ``attr``) or raise :class:`NotRun` saying what is missing."""
    try:
        mod = importlib.import_module(module)
    except Exception as exc:
        raise NotRun(f"{module} not importable ({type(exc).__name__}: {exc})") from None
    if attr is None:
        return mod
    if not hasattr(mod, attr):
        raise NotRun(f"{module}.{attr} does not exist yet")
    return getattr(mod, attr)


def require_backend(name: str) -> None:
    """Raise :class:`NotRun` unless interaction backend ``name`` is registered."""
    be = require("vbi_backends.backends")
    names = be.backends()
    if name not in names:
        raise NotRun(f"backend {name!r} not registered (available: {', '.join(names)})")


@dataclass
class Outcome:
    """What a case measured.

    Attributes
    ----------
    error : float
        The measured error (its meaning in ``error_label``).
    tolerance : float
        The bound it must meet; ``tolerance_source`` says where it comes from.
    figure : str or None
        File name of the figure (in the figures folder).
    passed : bool or None
        Verdict; default ``error <= tolerance``.
    notes : list of str
        Measured facts worth stating (each built from numbers of the run).
    tables : list of str
        Markdown tables.
    data : dict
        Numbers other parts of the report reuse (e.g. the performance table).
    """

    error: float
    tolerance: float
    error_label: str
    tolerance_source: str
    figure: str | None = None
    passed: bool | None = None
    notes: list[str] = field(default_factory=list)
    tables: list[str] = field(default_factory=list)
    data: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Case:
    """A registered validation case."""

    id: str
    group: str
    title: str
    checks: str
    reference: str
    fn: Callable[[Context], Outcome]
    quick: bool = True


@dataclass
class CaseResult:
    """The record of one run of a case."""

    case: Case
    status: str
    outcome: Outcome | None
    reason: str
    seconds: float


@dataclass
class Context:
    """Run settings passed to every case.

    Attributes
    ----------
    quick : bool
        Few samples and coarse meshes (the ``--quick`` mode).
    figures : Path
        Folder of the figures.
    dpi : int
        Figure resolution.
    """

    quick: bool
    figures: Path
    dpi: int = 80

    def n(self, quick: int, full: int) -> int:
        """A sample count: ``quick`` in quick mode, ``full`` otherwise."""
        return quick if self.quick else full

    def savefig(self, fig: Any, name: str) -> str:
        """Save a figure as ``figures/<name>.png``, close it, return the file name."""
        import matplotlib.pyplot as plt

        self.figures.mkdir(parents=True, exist_ok=True)
        fname = f"{name}.png"
        fig.savefig(self.figures / fname, dpi=self.dpi, bbox_inches="tight")
        plt.close(fig)
        return fname


CASES: list[Case] = []


def case(id: str, group: str, title: str, checks: str, reference: str, *,
         quick: bool = True) -> Callable[[Callable[[Context], Outcome]], Callable]:
    """Register a validation case (decorator)."""

    def deco(fn: Callable[[Context], Outcome]) -> Callable[[Context], Outcome]:
        CASES.append(Case(id, group, title, checks, reference, fn, quick))
        return fn

    return deco


def run_case(c: Case, ctx: Context) -> CaseResult:
    """Run one case, catching "not available" and crashes (see the module docstring)."""
    import matplotlib.pyplot as plt

    t0 = time.perf_counter()
    try:
        out = c.fn(ctx)
    except NotRun as exc:
        return CaseResult(c, "not run", None, str(exc), time.perf_counter() - t0)
    except (ImportError, AttributeError) as exc:
        msg = f"{type(exc).__name__}: {exc}"
        if isinstance(exc, AttributeError) and "module" not in str(exc):
            tb = traceback.format_exc(limit=-3)
            return CaseResult(c, "error", None, f"{msg}\n{tb}", time.perf_counter() - t0)
        return CaseResult(c, "not run", None, f"dependency missing ({msg})",
                          time.perf_counter() - t0)
    except Exception as exc:
        tb = traceback.format_exc(limit=-4)
        return CaseResult(c, "error", None, f"{type(exc).__name__}: {exc}\n{tb}",
                          time.perf_counter() - t0)
    finally:
        plt.close("all")
    ok = out.passed
    if ok is None:
        ok = bool(math.isfinite(out.error) and out.error <= out.tolerance)
    return CaseResult(c, "pass" if ok else "fail", out, "", time.perf_counter() - t0)


def fmt(v: float, digits: int = 3) -> str:
    """Compact number formatting for the report."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if v == 0:
        return "0"
    a = abs(v)
    if 1e-3 <= a < 1e4:
        return f"{v:.{digits}g}"
    return f"{v:.{digits - 1}e}"


def md_table(header: list[str], rows: list[list[Any]]) -> str:
    """A Markdown table from a header and rows (numbers formatted with :func:`fmt`)."""
    def cell(v: Any) -> str:
        if isinstance(v, float):
            return fmt(v)
        return str(v)

    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cell(v) for v in r) + " |" for r in rows]
    return "\n".join(lines)
