"""The values that cross the loop: what a robot measures, what a policy answers.

Every closed loop in pushmpc — the simulation driver :func:`pushmpc.simulate`, a ROS node, a
hand-written loop — is the same three lines::

    meas = plant.reset()
    for _ in range(n):
        step = policy.step(meas)      # a ControlStep
        meas = plant.step(step.command)

A *policy* (:class:`Policy`) is the path-following :class:`~pushmpc.control.LTVMPC` or the
multi-push :class:`~pushmpc.planning.ManipulationTask`; a *plant* (:class:`Plant`) is a
simulation or a robot.

Timing (the paper's Algorithm 1)
--------------------------------
The robot's state includes its commanded velocity. At control instant ``t_k``
``policy.step(meas_k)`` returns ``command`` = ``(v_k, ω_k)``, the velocity to send **now**, held
for ``[t_k, t_k + T_s)``; it was formed at the previous step as ``(v, ω)_{k−1} + T_s u[k−1]``
(at the first step it is the velocity the policy was reset with). The step then forms the error
``e[k]`` from ``meas_k`` and that command, solves the QP for ``u[k]``, and the next command
``next_command = command + T_s u[k]`` is the one the following call returns. A plant's
``step(command)`` applies it for one control period and returns the measurement at ``t_{k+1}``.
This is the paper's one-step structure: the input ``u[k]`` computed at ``t_k`` changes the
velocity applied from ``t_{k+1}`` on, so the computation has a whole period to finish.

This module imports only NumPy.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

__all__ = ["ControlStep", "Measurement", "Plan", "Plant", "Policy", "Status", "TaskFailed"]


class TaskFailed(RuntimeError):
    """A run started but could not finish its task (no plan, contact lost beyond recovery, a
    time limit): the command line exits with code 3 and one line saying why."""


@dataclass(frozen=True)
class Measurement:
    """What the robot measures at one control instant (Σ_w, SI units)."""

    t: float
    """Time since reset [s]."""
    robot_pose: NDArray[np.float64]
    """Robot axle centre and heading ``(x, y, θ)`` [m, m, rad]."""
    robot_velocity: NDArray[np.float64]
    """Measured forward speed and turn rate ``(v, ω)`` [m/s, rad/s]."""
    object_pose: NDArray[np.float64]
    """Object centre and heading ``(x, y, θ)`` [m, m, rad]."""


class Status(enum.Enum):
    """How a controller step produced its command."""

    SOLVED = "solved"
    """The QP was solved to tolerance; ``u[k]`` is its first input."""
    FALLBACK_SHIFT = "fallback-shift"
    """The QP was not solved; ``u[k]`` is the previous plan shifted by one step."""
    FALLBACK_BRAKE = "fallback-brake"
    """The QP failed more than ``horizon`` times in a row (or there was no plan to shift): a
    bounded deceleration towards rest."""
    DONE = "done"
    """A task has finished: the command is zero and stays zero."""
    HOLD = "hold"
    """A task waits for a re-plan computed off the control loop: a bounded deceleration to
    rest (:class:`pushmpc.task.worker.Hold`), no QP."""

    @property
    def ok(self) -> bool:
        """True when the command comes from a solved QP (or a finished task, or a task's hold
        while it re-plans)."""
        return self in (Status.SOLVED, Status.DONE, Status.HOLD)


class Plan:
    """The controller's prediction over its horizon ``p`` (the QP's solution, or the shifted
    previous plan on a fallback). Stage ``i`` spans ``[t_k + i T_s, t_k + (i+1) T_s)``.

    Built from the solution vector and its index arrays; the arrays are extracted on first
    access (a step that nobody inspects pays nothing for its plan).
    """

    __slots__ = ("_e0", "_errors", "_forces", "_ie", "_if", "_inputs", "_iu", "_x")

    def __init__(self, errors: NDArray[np.float64] | None = None,
                 inputs: NDArray[np.float64] | None = None,
                 forces: NDArray[np.float64] | None = None, *,
                 solution: NDArray[np.float64] | None = None,
                 index: tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]] | None
                 = None, e0: NDArray[np.float64] | None = None) -> None:
        self._errors, self._inputs, self._forces = errors, inputs, forces
        self._x, self._e0 = solution, e0
        self._ie: NDArray[np.int64] | None = None
        self._iu: NDArray[np.int64] | None = None
        self._if: NDArray[np.int64] | None = None
        if index is not None:
            self._ie, self._iu, self._if = index
        if solution is None and (errors is None or inputs is None or forces is None):
            raise ValueError("Plan needs errors, inputs and forces (or a solution and index)")

    @property
    def errors(self) -> NDArray[np.float64]:
        """Predicted tracking errors ``e[k], e[k+1], …, e[k+p]`` (p+1, 5): ``(e_x, e_y, e_θ,
        e_v, e_ω)`` [m, m, rad, m/s, rad/s]; row 0 is the measured error."""
        if self._errors is None:
            assert self._x is not None and self._ie is not None and self._e0 is not None
            out = np.empty((self._ie.shape[0] + 1, self._ie.shape[1]))
            out[0] = self._e0
            out[1:] = self._x[self._ie]
            self._errors = out
        return self._errors

    @property
    def inputs(self) -> NDArray[np.float64]:
        """Planned inputs ``u[k+i] = (a, ε)`` (p, 2) [m/s², rad/s²]."""
        if self._inputs is None:
            assert self._x is not None and self._iu is not None
            self._inputs = self._x[self._iu]
        return self._inputs

    @property
    def forces(self) -> NDArray[np.float64]:
        """Planned contact forces ``f_c[k+i] = (f_1R, f_1L, f_2R, f_2L)`` (p, 4) in units of the
        sliding force ``f_max`` (dimensionless); (p, 0) without the pushing constraint."""
        if self._forces is None:
            assert self._x is not None and self._if is not None
            self._forces = self._x[self._if]
        return self._forces

    @property
    def horizon(self) -> int:
        """Number of stages ``p``."""
        return int(self.inputs.shape[0])

    def __repr__(self) -> str:
        return f"Plan(horizon={self.horizon})"


@dataclass(slots=True)
class ControlStep:
    """A policy's answer to one measurement (see the module docstring for the timing).

    A value: treat it as read-only (it is not frozen only because frozen dataclasses are
    measurably slower to build, and one is built every control step)."""

    command: tuple[float, float]
    """``(v, ω)`` to send now, for ``[t_k, t_k + T_s)`` [m/s, rad/s]."""
    next_command: tuple[float, float]
    """``(v, ω)`` formed at this step, sent at ``t_{k+1}`` (the next step's ``command``)."""
    status: Status
    """How ``u[k]`` was obtained (``status.ok``: from a solved QP)."""
    solver_status: str
    """The QP solver's own status string (``"solved"``, ``"max_iter_reached"``, …)."""
    inputs: tuple[float, float]
    """``u[k] = (a, ε)`` [m/s², rad/s²]."""
    forces: tuple[float, float, float, float]
    """``f_c[k]`` in units of ``f_max`` (NaN when the QP was not solved; 0 without the pushing
    constraint)."""
    error: NDArray[np.float64]
    """The error ``e[k]`` the step started from (paper eq. (errordef))."""
    reference: NDArray[np.float64]
    """The robot's reference ``ξ_d(t_k) = (x, y, θ, v, ω)``."""
    object_reference: NDArray[np.float64] | None
    """The object's reference pose at ``t_k`` (None when no object is being pushed)."""
    plan: Plan | None
    """The prediction behind ``u[k]`` (None on a braking fallback)."""
    iterations: int
    """QP solver iterations."""
    push_slack: float
    """``Σ |s⁺ − s⁻|`` over the horizon: violation of the pushing equality (NaN if unsolved)."""
    solve_time: float
    """Wall time of the QP update and solve [s]."""
    step_time: float
    """Wall time of the whole step [s]."""
    phase: str = ""
    """A task's phase label (``push1``, ``back1``, ``around1``, ``approach2``, …); ``""`` for
    a plain path-following controller."""
    contact: bool | None = None
    """A task's contact test on this measurement (None: not tested)."""
    done: bool = False
    """True once a task has finished (the loop may stop)."""


@runtime_checkable
class Policy(Protocol):
    """Anything that answers a measurement with a command: ``step(measurement) -> ControlStep``."""

    def step(self, measurement: Measurement) -> ControlStep:
        """One control step at ``measurement.t``."""
        ...


@runtime_checkable
class Plant(Protocol):
    """A robot pushing an object: ``reset`` then repeated ``step``; a context manager.

    Plants take their physical parameters and control period at construction.
    """

    name: str

    def reset(self, robot_pose: NDArray[np.float64] | None = None,
              object_pose: NDArray[np.float64] | None = None) -> Measurement:
        """Place robot (at rest) and object — at the construction-time poses when None — and
        return the first measurement (t = 0)."""
        ...

    def step(self, command: tuple[float, float]) -> Measurement:
        """Apply the velocity command ``(v, ω)`` for one control period; measure."""
        ...

    def close(self) -> None:
        """Release resources (renderers, files); safe to call twice."""
        ...

    def __enter__(self) -> Plant: ...

    def __exit__(self, *exc: object) -> None: ...
