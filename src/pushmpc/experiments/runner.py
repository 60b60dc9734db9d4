"""Closed loop: reference → LTV-MPC → plant → measurement, with a full log.

Timing follows the paper's Algorithm 1: at step k the command computed at step k−1 is sent,
the measurement is taken, the QP is solved and the next command is formed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pushmpc.control.mpc import LTVMPC
from pushmpc.experiments.metrics import summarize
from pushmpc.geometry import bumper_gap, relative_pose
from pushmpc.plants.base import Measurement, Plant, make_plant
from pushmpc.reference import PathReference, reference_from_scenario
from pushmpc.scenario import Scenario

__all__ = ["LOG_COLUMNS", "RunResult", "initial_poses", "run_closed_loop"]

LOG_COLUMNS = (
    "t", "robot_x", "robot_y", "robot_theta", "robot_v", "robot_omega", "obj_x", "obj_y",
    "obj_theta", "ref_x", "ref_y", "ref_theta", "ref_v", "ref_omega", "ref_obj_x", "ref_obj_y",
    "ref_obj_theta", "rel_x", "rel_y", "rel_theta", "gap", "overlap", "e_x", "e_y", "e_theta",
    "e_v", "e_omega", "cmd_v", "cmd_omega", "a", "eps", "f1R", "f1L", "f2R", "f2L", "status",
    "iterations", "push_slack", "solve_time", "step_time",
)


@dataclass
class RunResult:
    """A finished closed-loop run."""

    scenario: Scenario
    reference: PathReference
    log: dict[str, NDArray[Any]]
    summary: dict[str, Any]


def initial_poses(sc: Scenario, ref: PathReference) -> tuple[NDArray[np.float64], ...]:
    """Robot and object poses at t = 0: the robot at ξ_d(0) displaced by the initial error e(0)
    (expressed in the reference frame), the package touching the bumper, its centre
    ``task.object_offset`` to the left of the bumper's centre (0: centred)."""
    xi_d, _ = ref.robot(0.0)
    e = np.asarray(sc.task.initial_error, dtype=float)
    c, s = math.cos(xi_d[2]), math.sin(xi_d[2])
    robot = np.array([xi_d[0] + c * e[0] - s * e[1], xi_d[1] + s * e[0] + c * e[1], xi_d[2] + e[2]])
    d = ref.d
    off = sc.task.object_offset
    c, s = math.cos(robot[2]), math.sin(robot[2])
    obj = np.array([robot[0] + d * c - off * s, robot[1] + d * s + off * c, robot[2]])
    return robot, obj


def run_closed_loop(
    sc: Scenario,
    plant: Plant | None = None,
    *,
    pushing_constraint: bool | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> RunResult:
    """Run ``sc`` in closed loop and return the log and summary metrics.

    ``pushing_constraint`` overrides the scenario's setting (the paper's with/without study).
    """
    if pushing_constraint is not None:
        sc = replace(sc, controller=replace(sc.controller, pushing_constraint=pushing_constraint))
    ref = reference_from_scenario(sc)
    ctrl = LTVMPC.from_scenario(sc, ref)
    own = plant is None
    plant = plant if plant is not None else make_plant(sc.plant)
    Ts = sc.controller.Ts
    n = round(sc.duration / Ts) + 1
    robot0, obj0 = initial_poses(sc, ref)
    e0 = np.asarray(sc.task.initial_error, dtype=float)
    _, v0 = ref.robot(0.0)
    ctrl.reset(v=float(v0[0] + e0[3]), omega=float(v0[1] + e0[4]))
    rows: dict[str, list[Any]] = {k: [] for k in LOG_COLUMNS}
    try:
        meas: Measurement = plant.reset(sc, robot0, obj0)
        for k in range(n):
            t = k * Ts
            cmd = ctrl.command  # Algorithm 1, line 1: send the previous command
            info = ctrl.step(t, meas.robot_pose, meas.object_pose)
            _log(rows, sc, ref, meas, t, info.error, cmd, info)
            if progress is not None:
                progress(k + 1, n)
            if k < n - 1:
                meas = plant.step(*cmd)
    finally:
        if own:
            plant.close()
    log = {k: np.asarray(v) for k, v in rows.items()}
    return RunResult(sc, ref, log, summarize(log, Ts))


def _log(rows: dict[str, list[Any]], sc: Scenario, ref: PathReference, m: Measurement, t: float,
         e: NDArray[np.float64], cmd: tuple[float, float], info: Any) -> None:
    xi_d, _ = ref.robot(t)
    od = (xi_d[0] + ref.d * math.cos(xi_d[2]), xi_d[1] + ref.d * math.sin(xi_d[2]), xi_d[2])
    rel = relative_pose(m.robot_pose, m.object_pose)
    gap, overlap = bumper_gap(m.robot_pose, m.object_pose, sc.object.size, sc.robot.bumper_offset,
                              sc.robot.bumper_width)
    vals = (
        t, *m.robot_pose, *m.robot_velocity, *m.object_pose, *xi_d, *od, *rel, gap, overlap, *e,
        *cmd, info.a, info.eps, *info.forces, info.status, info.iterations, info.push_slack,
        info.solve_time, info.step_time,
    )
    for k, v in zip(LOG_COLUMNS, vals, strict=True):
        rows[k].append(v)
