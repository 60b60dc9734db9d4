"""SIGINT/SIGTERM that are never lost, even when they arrive inside a C callback.

Python runs a signal handler between two bytecodes of the main thread; if those bytecodes belong
to a function called back from C (numba's LLVM object cache writing its files, a ctypes
comparator), the handler's exception is printed as "Exception ignored ..." and swallowed, and the
command would carry on to the end and write its output as if nothing had happened. So the
swallowed exception, which CPython hands to :data:`sys.unraisablehook`, is *remembered* there
while :func:`signals_raise` is active (and not printed: it is raised again, so nothing is
hidden), and :func:`raise_pending` — called at every step of the closed loops (``simulate``, the
ROS node), by the sweep after each row and by :meth:`pushmpc.outfolder.OutputFolder.commit` —
raises it where it can no longer be swallowed. An interrupt that propagated normally is not
remembered: code that catches it on purpose (the ROS node keeps its outputs on Ctrl-C) is not
interrupted a second time.
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any

__all__ = ["Terminated", "raise_pending", "signals_raise"]


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C so that every cleanup that handles SIGINT handles it too."""


#: The interrupt a C callback swallowed; cleared when :func:`raise_pending` raises it again or
#: when :func:`signals_raise` ends.
_pending: type[KeyboardInterrupt] | None = None


def raise_pending() -> None:
    """Raise the interrupt that a C callback swallowed since the last call (once)."""
    global _pending
    exc, _pending = _pending, None
    if exc is not None:
        raise exc()


@contextmanager
def signals_raise() -> Iterator[None]:
    """SIGINT raises :class:`KeyboardInterrupt`, SIGTERM :class:`Terminated` (once; a second
    SIGTERM while cleaning up is ignored); one swallowed by a C callback is remembered for
    :func:`raise_pending`.

    Only on the main thread (elsewhere Python cannot install handlers; the block runs as is).
    """
    global _pending
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    terminated = False

    def on_int(signum: int, frame: FrameType | None) -> None:
        raise KeyboardInterrupt

    def on_term(signum: int, frame: FrameType | None) -> None:
        nonlocal terminated
        if not terminated:
            terminated = True
            raise Terminated()

    def unraisable(info: Any) -> None:
        global _pending
        if isinstance(info.exc_value, KeyboardInterrupt):
            _pending = type(info.exc_value)
        else:
            old_hook(info)

    _pending = None
    old_int = signal.signal(signal.SIGINT, on_int)
    old_term = signal.signal(signal.SIGTERM, on_term)
    old_hook = sys.unraisablehook
    sys.unraisablehook = unraisable
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old_int)
        signal.signal(signal.SIGTERM, old_term)
        sys.unraisablehook = old_hook
        _pending = None
