"""Old import path of :mod:`validation.harness` (kept while a case module still uses it)."""

from __future__ import annotations

from .harness import (  # noqa: F401
    CASES,
    Case,
    CaseResult,
    Context,
    NotRun,
    Outcome,
    case,
    fmt,
    md_table,
    require,
    run_case,
)
