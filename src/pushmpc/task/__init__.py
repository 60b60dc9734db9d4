"""The multi-push task executive: plan, push, reposition, re-plan (:class:`ManipulationTask`).

It sits above :mod:`pushmpc.planning` (which never imports the controller) and
:mod:`pushmpc.control`: each push and each repositioning manoeuvre is tracked by an
:class:`~pushmpc.control.LTVMPC`; planning and re-planning run beside the control loop in a
worker (:mod:`pushmpc.task.worker`).
"""

from __future__ import annotations

from pushmpc.task.executive import (
    ContactError,
    ContactLostError,
    ManipulationSettings,
    ManipulationTask,
    TaskTimeoutError,
)

__all__ = ["ContactError", "ContactLostError", "ManipulationSettings", "ManipulationTask",
           "TaskTimeoutError"]
