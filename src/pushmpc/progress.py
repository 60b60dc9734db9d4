"""Progress feedback on stderr, from tqdm: a live bar with ETA on a terminal, a few plain lines
otherwise (logs and CI get one line per tenth of the work, never a wall of carriage returns)."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import Any

__all__ = ["Progress", "loop_progress"]


class Progress:
    """``advance(label)`` after each of ``total`` items (``total=None``: unknown length)."""

    def __init__(self, total: int | None, desc: str, unit: str = "it",
                 enabled: bool = True) -> None:
        self.total, self.desc, self.unit = total, desc, unit
        self.enabled = enabled
        self.tty = sys.stderr.isatty()
        self.count = 0
        self._t0 = time.perf_counter()
        self._next_line = 0.0
        self._bar: Any = None
        if enabled and self.tty:
            from tqdm import tqdm

            self._bar = tqdm(total=total, desc=desc, unit=unit, file=sys.stderr,
                             dynamic_ncols=True, leave=True)

    def advance(self, label: str = "", n: int = 1) -> None:
        """Count ``n`` more items done; ``label`` names the latest."""
        self.count += n
        if not self.enabled:
            return
        if self._bar is not None:
            if label:
                self._bar.set_postfix_str(label, refresh=False)
            self._bar.update(n)
            return
        # Not a terminal: a line at each tenth of a known total (every item for ≤ 20 items),
        # every 10 s of wall time for an unknown one.
        el = time.perf_counter() - self._t0
        if self.total is not None:
            step = max(1, self.total // 10) if self.total > 20 else 1
            due = self.count % step == 0 or self.count == self.total
        else:
            due = el >= self._next_line
            if due:
                self._next_line = el + 10.0
        if due:
            of = f"/{self.total}" if self.total is not None else ""
            sys.stderr.write(f"{self.desc}: {self.count}{of} {self.unit} {el:.1f} s"
                             + (f"  {label}" if label else "") + "\n")
            sys.stderr.flush()

    def close(self) -> None:
        """Finish the bar."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None


class _LoopBar:
    def __init__(self, callback: Callable[..., None] | None, bar: Progress | None) -> None:
        self._cb, self._bar = callback, bar

    def __call__(self, meas: Any, step: Any) -> None:
        if self._cb is not None:
            self._cb(meas, step)
        if self._bar is not None:
            self._bar.advance(getattr(step, "phase", "") or "")

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def loop_progress(progress: bool | Callable[..., None], total: int | None,
                  label: str) -> _LoopBar:
    """The per-step hook of a closed loop: a :class:`Progress` bar (``True``), a user callback,
    or nothing (``False``)."""
    if callable(progress):
        return _LoopBar(progress, None)
    if progress:
        return _LoopBar(None, Progress(total, label, unit="steps"))
    return _LoopBar(None, None)
