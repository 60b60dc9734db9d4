"""Planning off the control loop: one background thread, one job at a time, and the safe command
the task executive sends while it waits.

A re-plan (:meth:`PushPlanner.plan`, the repositioning search) can take seconds; run inside
:meth:`ManipulationTask.step <pushmpc.task.ManipulationTask.step>` it would stop a real robot's
control loop for that long. :class:`PlanningWorker` runs it on one daemon thread instead
(NumPy and shapely release the GIL in their kernels), while the executive keeps answering every
control period with the command of :class:`Hold`: a bounded, jerk-limited deceleration from the
last command to rest (the package stays on the bumper when it is in contact).

``mode = "inline"`` runs each job synchronously inside :meth:`PlanningWorker.submit` — the
executive then adopts the result in the same step, exactly as without a worker, so simulations
stay bit-for-bit reproducible.
"""

from __future__ import annotations

import math
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pushmpc.interfaces import ControlStep, Measurement, Status
from pushmpc.model.params import RobotParams
from pushmpc.planning.errors import PlanningError
from pushmpc.planning.planner import PushPlanner, TaskPlan
from pushmpc.planning.repositioning import Repositioning
from pushmpc.planning.robot_reference import RobotPathReference

__all__ = ["PLANNING_MODES", "Hold", "PendingPlan", "PlanningJob", "PlanningStats",
           "PlanningWorker", "plan_job", "repositioning_job", "shifted"]

PLANNING_MODES = ("inline", "thread")
"""``ManipulationSettings.planning``: ``"inline"`` (inside ``step``) or ``"thread"``."""


class PlanningJob:
    """A handle on one submitted job: :meth:`done`, :meth:`result`, :meth:`cancel`."""

    def __init__(self, fn: Callable[..., Any], args: tuple[Any, ...], label: str = "") -> None:
        self.fn = fn
        self.args = args
        self.label = label
        self._event = threading.Event()
        self._value: Any = None
        self._error: BaseException | None = None
        self._skipped = False
        self.cancelled = False
        """True once the job's result is no longer wanted (it is dropped)."""
        self.submitted = time.perf_counter()
        """:func:`time.perf_counter` at submission [s]."""
        self.started: float | None = None
        """… when the job began to run (None: not yet) [s]."""
        self.finished: float | None = None
        """… when it ended (None: not yet) [s]."""

    def run(self) -> None:
        """Run the job here (the worker thread, or the caller in inline mode); never raises:
        the job's exception is kept for :meth:`result`."""
        self.started = time.perf_counter()
        try:
            if self.cancelled:
                self._skipped = True
            else:
                self._value = self.fn(*self.args)
        except BaseException as exc:  # handed to result(), raised in the caller's step()
            self._error = exc
        finally:
            self.finished = time.perf_counter()
            self._event.set()

    def done(self) -> bool:
        """True when the job has finished (successfully or not) or was dropped unrun."""
        return self._event.is_set()

    def wait(self, timeout: float | None = None) -> bool:
        """Block until :meth:`done` (at most ``timeout`` [s]); return :meth:`done`."""
        return self._event.wait(timeout)

    def result(self) -> Any:
        """The job's return value; re-raises its exception. Raises ``RuntimeError`` when the
        job has not finished, or was cancelled before it ran."""
        if not self._event.is_set():
            raise RuntimeError(f"planning job {self.label!r} has not finished")
        if self._error is not None:
            raise self._error
        if self._skipped:
            raise RuntimeError(f"planning job {self.label!r} was cancelled")
        return self._value

    def cancel(self) -> None:
        """Drop the job: not run if it has not started, its result ignored if it has."""
        self.cancelled = True

    @property
    def wall_time(self) -> float:
        """Wall time the job ran (0 before it ran) [s]."""
        if self.started is None or self.finished is None:
            return 0.0
        return self.finished - self.started


class PlanningWorker:
    """Runs planning jobs one at a time, on one daemon thread (``mode = "thread"``) or in the
    caller (``"inline"``).

    Submitting a job cancels the previous one if it is still pending (only the newest result is
    wanted), so the queue never holds more than one live job and there is never more than one
    thread. The thread starts with the first job and ends in :meth:`close`; the worker is a
    context manager.
    """

    def __init__(self, mode: str = "thread", name: str = "pushmpc-planner") -> None:
        if mode not in PLANNING_MODES:
            raise ValueError(f"planning: {mode!r} is not one of {', '.join(PLANNING_MODES)}")
        self.mode = mode
        self.name = name
        self._queue: queue.Queue[PlanningJob | None] = queue.Queue()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()
        self._last: PlanningJob | None = None
        self._closed = False

    def submit(self, fn: Callable[..., Any], *args: Any, label: str = "") -> PlanningJob:
        """Queue ``fn(*args)`` (inline: run it now) and return its handle; a pending job
        submitted earlier is cancelled."""
        job = PlanningJob(fn, args, label)
        if self.mode == "inline":
            job.run()
            return job
        with self._lock:
            if self._closed:
                raise RuntimeError("the planning worker is closed")
            if self._last is not None and not self._last.done():
                self._last.cancel()
            self._last = job
            if self._thread is None or not self._thread.is_alive():
                self._thread = threading.Thread(target=self._loop, name=self.name, daemon=True)
                self._thread.start()
        self._queue.put(job)
        return job

    def _loop(self) -> None:
        while True:
            job = self._queue.get()
            if job is None:
                return
            job.run()  # a stale (cancelled) job is dropped unrun

    def cancel(self) -> None:
        """Cancel the pending job, if any (the thread stays for the next one)."""
        with self._lock:
            if self._last is not None:
                self._last.cancel()
            self._last = None

    @property
    def alive(self) -> bool:
        """True while the worker thread runs."""
        return self._thread is not None and self._thread.is_alive()

    def close(self, timeout: float | None = 30.0) -> None:
        """Cancel the pending job and end the thread (waiting at most ``timeout`` [s] for a
        job that is running: a planner's search is bounded by its time budget). Idempotent;
        a closed worker takes no more jobs in thread mode."""
        with self._lock:
            self._closed = True
            if self._last is not None:
                self._last.cancel()
            thread = self._thread
        if thread is not None and thread.is_alive():
            self._queue.put(None)
            thread.join(timeout)

    def __enter__(self) -> PlanningWorker:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class Hold:
    """The command while a plan is pending: from the command being applied, a deceleration to
    rest within the robot's acceleration (``max_accel``, ``max_ang_accel``) and jerk
    (``max_jerk``, ``max_ang_jerk``) limits, then rest.

    The same interface as the part of :class:`~pushmpc.control.LTVMPC` the executive and the
    ROS node use (``command``, ``reset``, ``step``, ``reference``); ``step`` keeps the paper's
    one-step delay: it returns the command formed at the previous step and forms the next.
    """

    def __init__(self, robot: RobotParams, Ts: float, reference: Any,
                 command: tuple[float, float] = (0.0, 0.0),
                 last_input: tuple[float, float] = (0.0, 0.0)) -> None:
        self.robot = robot
        self.Ts = float(Ts)
        self.reference = reference
        """The reference of the phase before the hold (what a ROS node shows meanwhile)."""
        self.fault_injector: Any = None
        self.reset(*command)
        self._u = [float(last_input[0]), float(last_input[1])]

    def reset(self, v: float = 0.0, omega: float = 0.0) -> None:
        """The command being applied is ``(v, ω)`` [m/s, rad/s]."""
        self._cmd = [float(v), float(omega)]
        self._u = [0.0, 0.0]

    @property
    def command(self) -> tuple[float, float]:
        """The command the next :meth:`step` returns [m/s, rad/s]."""
        return self._cmd[0], self._cmd[1]

    @property
    def last_input(self) -> tuple[float, float]:
        """The last input ``(a, ε)`` [m/s², rad/s²]."""
        return self._u[0], self._u[1]

    def _brake(self, i: int, a_max: float, jerk: float) -> float:
        """Advance component ``i`` (0: v, 1: ω) one period; return its input."""
        x, u, Ts = self._cmd[i], self._u[i], self.Ts
        if x == 0.0:
            want = 0.0
        else:  # the jerk-limited braking curve: the deceleration fades as the speed does
            want = -math.copysign(min(a_max, math.sqrt(2.0 * jerk * abs(x)), abs(x) / Ts), x)
        du = jerk * Ts
        a = min(max(want, u - du, -a_max), u + du, a_max)
        new = x + Ts * a
        if x == 0.0 or new * x < 0.0 or abs(new) < 1e-9:
            a, new = -x / Ts, 0.0  # |x| ≤ a_max Ts here: the last step stays within the limit
        self._cmd[i], self._u[i] = new, a
        return a

    def step(self, measurement: Measurement) -> ControlStep:
        """One period of the hold at ``measurement``."""
        t0 = time.perf_counter()
        rb = self.robot
        command = self.command
        a = self._brake(0, rb.max_accel, rb.max_jerk)
        eps = self._brake(1, rb.max_ang_accel, rb.max_ang_jerk)
        pose = np.asarray(measurement.robot_pose, dtype=float)
        return ControlStep(
            command=command, next_command=self.command, status=Status.HOLD,
            solver_status="planning", inputs=(a, eps), forces=(0.0, 0.0, 0.0, 0.0),
            error=np.zeros(5), reference=np.array([*pose, *self.command]),
            object_reference=None, plan=None, iterations=0, push_slack=0.0, solve_time=0.0,
            step_time=time.perf_counter() - t0)


@dataclass
class PlanningStats:
    """What a task's re-plans cost."""

    jobs: int = 0
    """Re-plans run (inline or on the worker)."""
    wait_s: float = 0.0
    """Control time spent holding for re-plans (``"thread"`` only) [s]."""
    wall_s: float = 0.0
    """Wall time of the re-plans [s]."""


@dataclass
class PendingPlan:
    """A re-plan running on the worker, and what to do with its result."""

    job: PlanningJob
    then: Callable[[Any, Measurement, tuple[float, float]], bool]
    """``then(result, measurement, command) -> finished``: adopts the result."""
    t: float
    """Measurement time at which the job was submitted [s]."""
    label: str
    kind: str
    """The phase kind before the hold (restored when the result is adopted)."""


# ---------------------------------------------------------------------------- the jobs
def plan_job(planner: PushPlanner, goal: NDArray[np.float64], start: NDArray[np.float64],
             robot_pose: NDArray[np.float64], face: str | None) -> TaskPlan | PlanningError:
    """The rest of the task planned from object pose ``start`` [m, m, rad], the robot at
    ``robot_pose`` touching ``face`` (None: free); the planner's error is returned, not
    raised (any other exception is raised)."""
    try:
        return planner.plan(start, goal, robot_pose=robot_pose, current_face=face)
    except PlanningError as exc:
        return exc


def repositioning_job(planner: PushPlanner, goal: NDArray[np.float64],
                      robot_pose: NDArray[np.float64],
                      object_pose: NDArray[np.float64], face: str, dirs: list[int], t0: float,
                      current_face: str) -> tuple[Any, ...]:
    """The manoeuvre to ``face`` from the measured poses, checked against the room relaxed to
    them, then at half its clearance: ``("repo", rp, room clearance [m], reduced)``; ``dirs[0]``
    is tried first (0: the shorter way, a re-approach). If every way is blocked, the rest is
    planned again to ``goal`` (the robot touching ``current_face``): ``("plan", TaskPlan or
    PlanningError)``. ``t0``: the time the manoeuvre starts [s]."""
    ws = planner.relaxed(object_pose, robot_pose, None)
    for room in (ws, replace(ws, clearance=0.5 * ws.clearance)):
        rp = None
        if dirs[0] == 0:
            rp = planner.check_repositioning(robot_pose, object_pose, face, 0, room, t0=t0)
        if rp is None:
            rp = planner.repositioning(robot_pose, object_pose, face, room, t0=t0,
                                       prefer=dirs[0])
        if rp is not None:
            return ("repo", rp, ws.clearance, room is not ws)
    return ("plan", plan_job(planner, goal, object_pose, robot_pose,
                             current_face))


def shifted(rp: Repositioning, t: float) -> Repositioning:
    """``rp`` with its reference starting at ``t`` [s] instead (a manoeuvre planned at the
    submission, adopted later; the same object when the times agree)."""
    dt = float(t) - rp.reference.t0
    if dt == 0.0:
        return rp
    ref = RobotPathReference(rp.reference.start, rp.reference.legs, t0=float(t))
    return replace(rp, reference=ref, contact_time=rp.contact_time + dt)
