"""Closed loop on the quasi-static plant: the paper's straight-line study, as outcomes; the single
driver against a hand-written loop; the command timing of Algorithm 1."""

from dataclasses import replace

import numpy as np
import pytest

import pushmpc
from pushmpc.experiments.reproduce import line_scenario
from pushmpc.interfaces import Measurement, Status
from pushmpc.simulation import LOG_COLUMNS, make_controller, make_plant, simulate


@pytest.fixture(scope="module")
def line_runs():
    out = {}
    for phi in (0.1, 0.2, 0.3, 0.4, 0.5):
        sc = line_scenario(phi, "quasistatic")
        out[phi] = (simulate(sc, pushing_constraint=True).summary,
                    simulate(sc, pushing_constraint=False).summary)
    return out


@pytest.mark.parametrize("phi", [0.1, 0.2, 0.3, 0.4, 0.5])
def test_line_converges_with_the_constraint(line_runs, phi):
    with_, _ = line_runs[phi]
    assert with_["final_position_error_m"] <= 0.01
    assert with_["final_orientation_error_deg"] <= 1.0
    assert with_["qp_failures"] == 0
    assert with_["contact_lost_s"] == 0.0


@pytest.mark.parametrize("phi", [0.1, 0.2, 0.3, 0.4, 0.5])
def test_constraint_reduces_lateral_slip(line_runs, phi):
    with_, without = line_runs[phi]
    assert with_["max_lateral_slip_m"] < without["max_lateral_slip_m"]
    assert with_["max_lateral_slip_m"] < 0.01
    assert with_["final_position_error_m"] < without["final_position_error_m"]


def test_run_is_deterministic():
    sc = line_scenario(0.2, "quasistatic", quick=True)
    a = simulate(sc).log
    b = simulate(sc).log
    for key in ("robot_x", "robot_y", "obj_x", "obj_y", "obj_theta", "cmd_v", "cmd_omega"):
        assert (a[key] == b[key]).all(), key


def test_object_feedback_corrects_an_offset_package():
    """A package 4 cm off-centre on the bumper: tracking the robot (the paper) keeps the offset as
    object error; our object feedback steers the package itself onto its reference."""
    sc = line_scenario(0.0, "quasistatic", quick=True)
    sc = replace(sc, task=replace(sc.task, object_offset=0.04))
    paper = simulate(sc).summary
    fb = simulate(replace(sc, controller=replace(sc.controller, object_feedback=True))).summary
    assert abs(paper["final_position_error_m"] - 0.04) < 0.005
    assert fb["final_position_error_m"] < 0.005
    assert fb["qp_failures"] == 0


@pytest.mark.parametrize("offset", [0.04, -0.04])
def test_object_offset_puts_the_package_on_the_named_side(offset):
    """``task.object_offset`` > 0 is the robot's left (+y in Σ_r), both signs."""
    sc = line_scenario(0.0, "quasistatic", quick=True)
    sc = replace(sc, task=replace(sc.task, object_offset=offset), duration=1.0)
    log = simulate(sc).log
    assert log["rel_y"][0] == pytest.approx(offset, abs=1e-9)
    # the world position agrees: the reference starts at the origin heading +x
    assert log["obj_y"][0] - log["robot_y"][0] == pytest.approx(offset, abs=1e-9)


def test_lateral_slip_is_measured_from_the_start():
    """``max_lateral_slip_m`` is the largest change of p_y from its initial value, not |p_y|: a
    package that starts 4 cm off-centre and stays put on a straight push slips ~0."""
    sc = line_scenario(0.0, "quasistatic", quick=True)
    sc = replace(sc, task=replace(sc.task, object_offset=0.04), duration=8.0)
    s = simulate(sc).summary
    assert s["max_lateral_slip_m"] < 1e-3


def _manual_loop(sc, n):
    plant = make_plant(sc)
    policy = pushmpc.make_policy(sc)
    meas = plant.reset()
    rows = []
    for _ in range(n):
        step = policy.step(meas)
        rows.append((meas, step))
        if step.done:
            break
        meas = plant.step(step.command)
    plant.close()
    return rows


def test_manual_loop_equals_simulate_for_a_path_task():
    sc = replace(line_scenario(0.2, "quasistatic", quick=True), duration=6.0)
    res = simulate(sc)
    n = len(res.log["t"])
    rows = _manual_loop(sc, n)
    assert len(rows) == n == round(6.0 / sc.controller.Ts) + 1
    for k, (m, step) in enumerate(rows):
        assert m.t == res.log["t"][k]
        assert tuple(m.robot_pose) == (res.log["robot_x"][k], res.log["robot_y"][k],
                                       res.log["robot_theta"][k])
        assert tuple(m.object_pose) == (res.log["obj_x"][k], res.log["obj_y"][k],
                                        res.log["obj_theta"][k])
        assert step.command == (res.log["cmd_v"][k], res.log["cmd_omega"][k])
    last = rows[-1][0]
    np.testing.assert_array_equal(res.final_measurement.robot_pose, last.robot_pose)
    assert set(res.log) == set(LOG_COLUMNS)


class RecordingPlant:
    """A fake plant: the robot is wherever it is told, the object stays rigidly ahead; records
    every command it receives."""

    name = "recording"

    def __init__(self, robot_pose, object_pose, Ts):
        self.r0, self.o0, self.Ts = np.array(robot_pose), np.array(object_pose), Ts
        self.received = []

    def reset(self, robot_pose=None, object_pose=None):
        self.k = 0
        self.r, self.o = self.r0.copy(), self.o0.copy()
        return self._meas((0.0, 0.0))

    def step(self, command):
        self.received.append(tuple(command))
        v, w = command
        th = self.r[2]
        d = self.o[:2] - self.r[:2]
        self.r = self.r + self.Ts * np.array([v * np.cos(th), v * np.sin(th), w])
        c, s = np.cos(self.Ts * w), np.sin(self.Ts * w)
        self.o = np.array([*(self.r[:2] + np.array([c * d[0] - s * d[1], s * d[0] + c * d[1]])),
                           self.o[2] + self.Ts * w])
        self.k += 1
        return self._meas(command)

    def _meas(self, cmd):
        return Measurement(self.k * self.Ts, self.r.copy(), np.array(cmd, dtype=float),
                           self.o.copy())

    def close(self):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def test_algorithm1_one_step_command_delay():
    """The command sent over [t_k, t_k+1) is the one formed at step k−1: ``step.command`` equals
    the previous step's ``next_command``, and the plant receives exactly those, in order."""
    sc = replace(line_scenario(0.2, "quasistatic", quick=True), duration=3.0)
    from pushmpc.simulation import initial_poses

    robot0, obj0 = initial_poses(sc)
    plant = RecordingPlant(robot0, obj0, sc.controller.Ts)
    ctrl = make_controller(sc)
    first_command = ctrl.command
    res = simulate(sc, plant=plant, policy=ctrl)
    cmds = list(zip(res.log["cmd_v"], res.log["cmd_omega"], strict=True))
    assert cmds[0] == first_command  # the velocity the controller was reset with
    assert plant.received == cmds[:-1]  # the last row only measures
    # and the commanded velocity changes by Ts·u[k−1]: v_k = v_{k−1} + Ts a_{k−1}
    a = res.log["a"]
    np.testing.assert_allclose(np.diff(res.log["cmd_v"]), sc.controller.Ts * a[:-1],
                               atol=1e-12)


def test_control_step_reports_status_and_plan():
    sc = replace(line_scenario(0.2, "quasistatic", quick=True), duration=1.0)
    ctrl = make_controller(sc)
    plant = make_plant(sc)
    step = ctrl.step(plant.reset())
    assert step.status is Status.SOLVED and step.status.ok
    p = sc.controller.horizon
    assert step.plan is not None and step.plan.horizon == p
    assert step.plan.errors.shape == (p + 1, 5) and step.plan.forces.shape == (p, 4)
    np.testing.assert_array_equal(step.plan.errors[0], step.error)
    assert step.plan.inputs[0].tolist() == list(step.inputs)
    assert step.next_command == ctrl.command
