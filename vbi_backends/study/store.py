"""The embedded SQLite store of a study (``<out>/study.sqlite``).

One row per task, keyed by the task key, committed as soon as the task is
finished, by the parent process only (workers return their results; they never
touch the database). The database runs in WAL mode with ``synchronous=FULL``:
every committed task survives a SIGKILL of the runner (and a power loss).

Tables
------
``meta(key, value)``
    ``fingerprint`` (see :attr:`Study.fingerprint`), ``task`` (task function
    identity), ``definition`` (the study as JSON), ``schema``, ``code`` (the identity
    of the code that computed the results, :func:`vbi_backends.study.identity.code_identity`)
    and, once a run resumed results of other code, ``code_history`` (every identity).
``tasks(key, i_sample, i_speed, i_description, i_backend, sample, speed,
description, backend, status, error, elapsed, worker, attempts, history)``
    One row per task; ``status`` is ``"ok"`` or ``"failed"``; ``history`` is
    the NPZ file of the time histories (relative to the output folder) or NULL.
``metrics(key, name, value)``
    The metrics of the finished tasks, ``value`` a REAL (float64, exact).
``attempts(id, key, status, elapsed, worker, error, finished)``
    An append-only log: one row per committed outcome, so a task computed twice
    would show up as two rows.
``outputs(path, sha256)``
    The SHA-256 of every output file as this study last wrote it (path relative
    to the folder): a file whose content differs was edited by someone else and
    is never overwritten or deleted without ``overwrite``/``--overwrite``.

The full traceback of every failed task is in ``tasks.error``:
``vbi study -o DIR --show-failures``, :func:`read_failures`, or
``sqlite3 DIR/study.sqlite "SELECT key, error FROM tasks WHERE status = 'failed'"``.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import sqlite3
import time
import warnings
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .definition import Study, StudyError, Task

__all__ = ["STORE_BYTES_PER_METRIC", "STORE_BYTES_PER_TASK", "STORE_NAME", "StudyStore",
           "TaskOutcome", "file_sha256", "read_failures"]

STORE_NAME = "study.sqlite"
#: Disk space of the store per task (its row and attempt) and per stored metric of a task,
#: bytes: the template study's store is 98,304 B for 64 tasks x 7 metrics (1,536 B per
#: task with SQLite's fixed pages); 500 + 7 x 100 = 1,200 B stays under it.
STORE_BYTES_PER_TASK, STORE_BYTES_PER_METRIC = 500, 100
_SCHEMA = "1"

_DDL = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS tasks (
    key TEXT PRIMARY KEY,
    i_sample INTEGER NOT NULL, i_speed INTEGER NOT NULL,
    i_description INTEGER NOT NULL, i_backend INTEGER NOT NULL,
    sample INTEGER NOT NULL, speed REAL NOT NULL,
    description TEXT NOT NULL, backend TEXT NOT NULL,
    status TEXT NOT NULL, error TEXT, elapsed REAL, worker TEXT,
    attempts INTEGER NOT NULL DEFAULT 1, history TEXT
);
CREATE TABLE IF NOT EXISTS metrics (
    key TEXT NOT NULL, name TEXT NOT NULL, value REAL,
    PRIMARY KEY (key, name)
);
CREATE TABLE IF NOT EXISTS attempts (
    id INTEGER PRIMARY KEY AUTOINCREMENT, key TEXT NOT NULL, status TEXT NOT NULL,
    elapsed REAL, worker TEXT, error TEXT, finished REAL NOT NULL
);
CREATE TABLE IF NOT EXISTS outputs (path TEXT PRIMARY KEY, sha256 TEXT NOT NULL);
"""


@dataclass
class TaskOutcome:
    """What a worker sends back for one task (picklable, small).

    Attributes
    ----------
    key : str
        Task key.
    status : {"ok", "failed"}
    metrics : dict of str to float
        The metrics (empty for a failed task).
    error : str or None
        ``"ExceptionType: message"`` plus the traceback of a failed task.
    elapsed : float
        Wall time of the task in the worker, s.
    worker : str
        ``host:pid`` of the worker process.
    histories : dict of str to ndarray or None
        Time histories to store as NPZ (only when the study asks for them).
    """

    key: str
    status: str
    metrics: dict[str, float] = field(default_factory=dict)
    error: str | None = None
    elapsed: float = 0.0
    worker: str = ""
    histories: dict[str, Any] | None = None


class StudyStore:
    """SQLite store of one study in an output folder.

    Parameters
    ----------
    folder : path-like
        Output folder (created if missing).
    study : Study
        The study; a folder holding a different study (another fingerprint or
        task function) is refused unless ``force``.
    task_id : str
        Identity of the task function (stored and compared like the fingerprint).
    force : bool
        Discard the stored results of a different study (or of other code) and start
        afresh.
    code : str, optional
        Identity of the code that will compute the results
        (:func:`~vbi_backends.study.identity.code_identity`; the runner passes it). A store
        whose results other code computed (or whose code was not recorded: a store of an
        earlier version) is refused unless ``force`` or ``keep_other_code``: resuming
        would mix results of two codes. ``None`` (reading a store): not checked, not
        recorded.
    keep_other_code : bool
        Resume results of other code anyway (a warning; ``meta.code_history`` keeps
        every identity).

    Raises
    ------
    StudyError
        If the folder holds a different study, or results of other code, and ``force``
        (or ``keep_other_code``) is false.
    """

    def __init__(self, folder: str | os.PathLike[str], study: Study, task_id: str, *,
                 force: bool = False, code: str | None = None,
                 keep_other_code: bool = False) -> None:
        self.folder = Path(folder)
        if self.folder.exists() and not self.folder.is_dir():
            raise StudyError(f"output {str(self.folder)!r} exists and is not a folder")
        self.path = self.folder / STORE_NAME
        self.study = study
        history: list[str] = []
        if self.path.exists():
            history = self._check_compatible(task_id, force, code, keep_other_code)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.conn = sqlite3.connect(self.path, timeout=30.0, isolation_level=None)
        self.conn.execute("PRAGMA journal_mode=WAL")
        self.conn.execute("PRAGMA synchronous=FULL")
        with self._tx():
            for stmt in _DDL.strip().split(";"):
                if stmt.strip():
                    self.conn.execute(stmt)
        meta = {"schema": _SCHEMA, "fingerprint": study.fingerprint, "task": task_id,
                "definition": json.dumps(study.to_dict(), sort_keys=True)}
        if code is not None:
            meta["code"] = code
            if history:
                meta["code_history"] = json.dumps(history)
        with self._tx():
            for k, v in meta.items():
                self.conn.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)", (k, v))

    # -- compatibility -------------------------------------------------------
    def _check_compatible(self, task_id: str, force: bool, code: str | None,
                          keep_other_code: bool) -> list[str]:
        """Refuse (or discard, with ``force``) a store of another study or other code;
        returns the code history to record when resuming results of other code."""
        try:
            conn = sqlite3.connect(self.path, timeout=30.0)
            try:
                rows = dict(conn.execute("SELECT key, value FROM meta").fetchall())
            finally:
                conn.close()
        except sqlite3.DatabaseError as exc:
            if not force:
                raise StudyError(f"output folder {str(self.folder)!r} holds an unreadable "
                                 f"study store ({exc}); use --force to start afresh") from None
            rows = {}
        same = (rows.get("fingerprint") == self.study.fingerprint
                and rows.get("task") == task_id)
        stored = rows.get("code")
        if same and (code is None or stored == code):
            return []
        if same and not force:
            was = stored or "an earlier version that did not record its code"
            if not keep_other_code:
                raise StudyError(
                    f"output folder {str(self.folder)!r} holds results computed by other "
                    f"code ({was}; now {code}): resuming would mix the two; use --force to "
                    "recompute them, or --keep-other-code to resume with them")
            warnings.warn(f"resuming results computed by other code ({was}; now {code})",
                          stacklevel=3)
            history = json.loads(rows.get("code_history") or "[]") or [was]
            return [*history, code]
        if not force:
            what = ("a different task function" if rows.get("fingerprint")
                    == self.study.fingerprint else "a different study")
            raise StudyError(
                f"output folder {str(self.folder)!r} holds {what} (its study.sqlite was made "
                "from another definition); choose another folder or use --force to discard it")
        ours = _read_output_hashes(self.path)
        for suffix in ("", "-wal", "-shm"):
            p = Path(str(self.path) + suffix)
            if p.exists():
                p.unlink()
        # Also the old study's outputs, so that an interrupted new run leaves no stale
        # table: only the files this store wrote and nobody edited since.
        for rel, digest in ours.items():
            p = self.folder / rel
            if p.is_file() and file_sha256(p) == digest:
                p.unlink()
        d = self.folder / "histories"
        if d.is_dir():
            for f in d.glob("*.npz"):
                f.unlink()

    def _tx(self) -> _Transaction:
        return _Transaction(self.conn)

    # -- reading ---------------------------------------------------------------
    def done_keys(self) -> set[str]:
        """Keys of the tasks finished successfully (they are never run again)."""
        return {r[0] for r in self.conn.execute("SELECT key FROM tasks WHERE status = 'ok'")}

    def status_counts(self, keys: Iterable[str] | None = None) -> dict[str, int]:
        """``{"ok": n, "failed": m}`` over ``keys`` (default: all rows)."""
        rows = self.conn.execute("SELECT key, status FROM tasks").fetchall()
        wanted = None if keys is None else set(keys)
        out = {"ok": 0, "failed": 0}
        for k, s in rows:
            if wanted is None or k in wanted:
                out[s] = out.get(s, 0) + 1
        return out

    def rows(self, tasks: Iterable[Task]) -> list[dict[str, Any]]:
        """The stored rows of ``tasks`` in the given order (tasks not stored are skipped).

        Each row: ``key, sample, speed, description, backend, status, error,
        history`` and ``metrics`` (dict name -> float).
        """
        cur = self.conn.execute(
            "SELECT key, status, error, history FROM tasks")
        stored = {k: (s, e, h) for k, s, e, h in cur}
        mets: dict[str, dict[str, float]] = {}
        for k, n, v in self.conn.execute("SELECT key, name, value FROM metrics"):
            mets.setdefault(k, {})[n] = math.nan if v is None else float(v)
        out = []
        for t in tasks:
            if t.key not in stored:
                continue
            s, e, h = stored[t.key]
            out.append({"key": t.key, "sample": t.sample, "speed": t.speed,
                        "description": t.description, "backend": t.backend, "status": s,
                        "error": e, "history": h, "metrics": mets.get(t.key, {})})
        return out

    def output_hash(self, rel: str) -> str | None:
        """SHA-256 of output ``rel`` (relative path) as this study last wrote it, or None."""
        row = self.conn.execute("SELECT sha256 FROM outputs WHERE path = ?", (rel,)).fetchone()
        return None if row is None else str(row[0])

    def set_output_hash(self, rel: str, digest: str | None) -> None:
        """Remember (``digest``) or forget (``None``) the content written to output ``rel``."""
        with self._tx():
            if digest is None:
                self.conn.execute("DELETE FROM outputs WHERE path = ?", (rel,))
            else:
                self.conn.execute("INSERT OR REPLACE INTO outputs VALUES (?, ?)", (rel, digest))

    def attempts(self) -> list[tuple[str, str]]:
        """The attempt log as ``(key, status)`` pairs in commit order."""
        return [(k, s) for k, s in
                self.conn.execute("SELECT key, status FROM attempts ORDER BY id")]

    # -- writing -------------------------------------------------------------
    def record(self, task: Task, outcome: TaskOutcome) -> None:
        """Commit one finished (or failed) task at once, in one transaction.

        Time histories, if any, are first written atomically to
        ``histories/<n>.npz``; the row references the file.
        """
        history = None
        if outcome.histories:
            history = self._write_history(task, outcome.histories)
        with self._tx():
            prev = self.conn.execute("SELECT attempts FROM tasks WHERE key = ?",
                                     (task.key,)).fetchone()
            attempts = 1 if prev is None else int(prev[0]) + 1
            i, j, k, m = task.index[:4]     # + (vehicle, lane) indices: in the key
            self.conn.execute(
                "INSERT OR REPLACE INTO tasks VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)",
                (task.key, i, j, k, m, task.sample, task.speed, task.description,
                 task.backend, outcome.status, outcome.error, outcome.elapsed,
                 outcome.worker, attempts, history))
            self.conn.execute("DELETE FROM metrics WHERE key = ?", (task.key,))
            self.conn.executemany(
                "INSERT INTO metrics VALUES (?, ?, ?)",
                [(task.key, n, _real(v)) for n, v in outcome.metrics.items()])
            self.conn.execute(
                "INSERT INTO attempts (key, status, elapsed, worker, error, finished) "
                "VALUES (?, ?, ?, ?, ?, ?)",
                (task.key, outcome.status, outcome.elapsed, outcome.worker, outcome.error,
                 time.time()))

    def _write_history(self, task: Task, histories: dict[str, Any]) -> str:
        import numpy as np

        from roadsurf.files import atomic_path

        folder = self.folder / "histories"
        folder.mkdir(exist_ok=True)
        i, j, k, m = task.index[:4]
        extra = "".join(f"_{c}{n:02d}" for c, n in zip(task.extra_letters, task.index[4:]))
        rel = f"histories/s{i:05d}_v{j:02d}_d{k:02d}_b{m:02d}{extra}.npz"
        with atomic_path(self.folder / rel) as tmp:
            np.savez_compressed(tmp, **{n: np.asarray(v) for n, v in histories.items()})
        return rel

    def close(self) -> None:
        """Close the connection (checkpoints the WAL)."""
        self.conn.close()

    def __enter__(self) -> StudyStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class _Transaction:
    """``BEGIN IMMEDIATE`` ... ``COMMIT`` (``ROLLBACK`` on error) on an autocommit connection."""

    def __init__(self, conn: sqlite3.Connection) -> None:
        self.conn = conn

    def __enter__(self) -> sqlite3.Connection:
        self.conn.execute("BEGIN IMMEDIATE")
        return self.conn

    def __exit__(self, exc_type: object, *rest: object) -> None:
        self.conn.execute("ROLLBACK" if exc_type else "COMMIT")


def _real(v: Any) -> float | None:
    """Metric value as a Python float (NaN stored as NULL, read back as NaN)."""
    x = float(v)
    return None if math.isnan(x) else x


def file_sha256(path: str | os.PathLike[str]) -> str:
    """Hex SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _read_output_hashes(db: Path) -> dict[str, str]:
    """``{path: sha256}`` of the outputs recorded in an existing store ({} if none)."""
    try:
        conn = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=30.0)
        try:
            return dict(conn.execute("SELECT path, sha256 FROM outputs").fetchall())
        finally:
            conn.close()
    except sqlite3.DatabaseError:        # unreadable store or one without the table
        return {}


def read_failures(folder: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The failed tasks of the study stored in ``folder``, with their full tracebacks.

    Parameters
    ----------
    folder : path-like
        A study's output folder (holding ``study.sqlite``).

    Returns
    -------
    list of dict
        In grid order: ``key, sample, speed, description, backend, attempts,
        worker, error`` (``error``: ``"Type: message"``, then the traceback).

    Raises
    ------
    StudyError
        If the folder holds no readable study store.
    """
    db = Path(folder) / STORE_NAME
    if not db.is_file():
        raise StudyError(f"no study store in {str(folder)!r} (missing {STORE_NAME})")
    try:
        conn = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=30.0)
        try:
            cur = conn.execute(
                "SELECT key, sample, speed, description, backend, attempts, worker, error "
                "FROM tasks WHERE status != 'ok' "
                "ORDER BY i_sample, i_speed, i_description, i_backend")
            names = [c[0] for c in cur.description]
            return [dict(zip(names, row)) for row in cur.fetchall()]
        finally:
            conn.close()
    except sqlite3.DatabaseError as exc:
        raise StudyError(f"{str(db)!r} is not a readable study store ({exc})") from None
