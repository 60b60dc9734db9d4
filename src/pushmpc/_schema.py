"""Field metadata for the settings dataclasses: documentation, unit range, choices.

Every parameter and settings dataclass of pushmpc (robot, object, controller, plants, scenario)
declares its fields with :func:`param`, so the default, the documentation and the allowed range
of each value are written once, beside the field; :mod:`pushmpc.scenario` reads them to validate
TOML files. This module imports nothing of pushmpc: it is the bottom of the layering.
"""

from __future__ import annotations

from dataclasses import MISSING, field
from typing import Any

__all__ = ["param"]


def param(default: Any = MISSING, doc: str = "", *, lo: float | None = None,
          hi: float | None = None, lo_open: bool = False,
          choices: tuple[str, ...] | None = None, n: int | None = None,
          factory: Any = MISSING, min_abs: float | None = None) -> Any:
    """A dataclass field with validation metadata.

    ``lo``/``hi`` bound numbers (``lo_open``: the lower bound is excluded; for a string field
    ``hi`` is its maximum length), ``choices`` lists the allowed strings, ``n`` is the length
    of a tuple of numbers, ``factory`` a default factory.
    ``min_abs``: a value that is not zero must be at least this in magnitude (for fields where 0
    means "none" but a tiny non-zero value is meaningless, e.g. a friction of 5e-324).
    Independently of the bounds, :mod:`pushmpc.scenario` refuses subnormal floats
    (0 < |x| < 2.2e-308) everywhere.
    """
    meta = {"doc": doc, "lo": lo, "hi": hi, "lo_open": lo_open, "choices": choices, "n": n,
            "min_abs": min_abs}
    if factory is not MISSING:
        return field(default_factory=factory, metadata=meta)
    return field(default=default, metadata=meta)
