"""What a running study shows: the one-line progress bar and the failed-task lines above it."""

from __future__ import annotations

import sys
import time
from typing import IO

from .store import TaskOutcome

__all__ = ["FailureLog", "Progress"]


class Progress:
    """A one-line progress bar: tasks done / total, failures, rate, ETA.

    Parameters
    ----------
    total : int
        Number of tasks in the grid.
    done : int
        Tasks already finished before this run (resumed).
    stream : file, default sys.stderr
    enabled : bool, optional
        Default: only when ``stream`` is a terminal.
    """

    def __init__(self, total: int, done: int = 0, *, stream: IO[str] | None = None,
                 enabled: bool | None = None, min_interval: float = 0.2) -> None:
        self.stream = sys.stderr if stream is None else stream
        if enabled is None:
            enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self.enabled = enabled
        self.total, self.start_done, self.done, self.failed = total, done, done, 0
        self.t0 = time.monotonic()
        self._last = -1.0
        self.min_interval = min_interval
        self.draw(force=True)

    def update(self, ok: bool) -> None:
        """Count one finished task (``ok=False``: failed) and redraw."""
        self.done += 1
        self.failed += 0 if ok else 1
        self.draw()

    def line(self) -> str:
        """The text of the bar."""
        width = 24
        frac = self.done / self.total if self.total else 1.0
        fill = round(width * frac)
        el = time.monotonic() - self.t0
        ran = self.done - self.start_done
        rate = ran / el if el > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else float("nan")
        eta_s = "--:--" if eta != eta else _hms(eta)
        fail = f", {self.failed} failed" if self.failed else ""
        return (f"[{'#' * fill}{'.' * (width - fill)}] {self.done}/{self.total} tasks{fail}"
                f"  {rate:.2f} task/s  ETA {eta_s}")

    def draw(self, force: bool = False) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if not force and now - self._last < self.min_interval and self.done < self.total:
            return
        self._last = now
        self.stream.write("\r" + self.line() + "\x1b[K")
        self.stream.flush()

    def note(self, text: str) -> None:
        """Write one line of text above the bar (or alone when the bar is off)."""
        if self.enabled:
            self.stream.write("\r\x1b[K")
        self.stream.write(text.rstrip("\n") + "\n")
        self.stream.flush()
        self.draw(force=True)

    def close(self) -> None:
        """Draw the final state and end the line."""
        if self.enabled:
            self.draw(force=True)
            self.stream.write("\n")
            self.stream.flush()


def _hms(s: float) -> str:
    s = round(s)
    h, rem = divmod(s, 3600)
    m, sec = divmod(rem, 60)
    return f"{h}:{m:02d}:{sec:02d}" if h else f"{m:02d}:{sec:02d}"


class FailureLog:
    """One line per failed task on a stream (above the progress bar), at most ``limit``."""

    def __init__(self, bar: Progress, stream: IO[str] | None, limit: int = 20) -> None:
        self.bar, self.stream, self.limit, self.n = bar, stream, limit, 0

    def add(self, outcome: TaskOutcome) -> None:
        """Write the first line of a failed ``outcome``'s error (nothing for ``"ok"``)."""
        if outcome.status == "ok" or self.stream is None:
            return
        self.n += 1
        if self.n <= self.limit:
            first = (outcome.error or "").split("\n", 1)[0]
            line = f"task {outcome.key} failed: {first}"
            if self.stream is self.bar.stream:
                self.bar.note(line)
            else:
                print(line, file=self.stream, flush=True)

    def close(self) -> None:
        """Write how many failures were not shown (beyond ``limit``)."""
        if self.stream is not None and self.n > self.limit:
            print(f"... and {self.n - self.limit} more failed task(s) (all in failures.csv; "
                  "tracebacks in the store)", file=self.stream, flush=True)
