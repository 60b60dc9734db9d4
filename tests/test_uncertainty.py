"""Uncertainty, sensing and faults as scenario features (issue 9, part 2): each section validated,
each feature exercised on both plants, metrics from the plant's true poses, seeds reproducible,
and the default controller robust to a slipperier bumper and a shove."""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np
import pytest

from pushmpc.control.settings import MPCSettings
from pushmpc.interfaces import Measurement
from pushmpc.plants.mujoco_plant import MujocoPlant
from pushmpc.plants.quasistatic import QuasiStaticPlant
from pushmpc.scenario import ObjectParams, RobotParams, ScenarioError, scenario_from_dict
from pushmpc.simulation import make_controller, make_plant, simulate
from pushmpc.uncertainty import (
    MeasurementChannel,
    QPFaultInjector,
    SensingSettings,
    random_streams,
)

PLANTS = ("quasistatic", "mujoco")
PAPER = {"object_feedback": False, "friction_margin": 1.0}


def _doc(plant: str = "quasistatic", duration: float = 12.0, length: float = 1.2,
         phi: float = 0.0, **sections: Any) -> dict[str, Any]:
    doc: dict[str, Any] = {
        "name": "u", "plant": plant, "duration": duration,
        "object": {"size": [0.3, 0.3], "mass": 2.0, "mu_ground": 0.5, "mu_pusher": 0.3},
        "task": {"initial_error": [0.0, phi, 0.0, 0.0, 0.0],
                 "segments": [{"kind": "line", "length": length}]},
    }
    doc.update(copy.deepcopy(sections))
    return doc


def _error(doc: dict[str, Any]) -> str:
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(doc)
    return str(info.value)


# ----------------------------------------------------------------------------- validation
@pytest.mark.parametrize(("section", "says"), [
    ({"sensing": {"position_noise": -0.001}}, "sensing.position_noise: -0.001 is out of"),
    ({"sensing": {"heading_noise_deg": 90.0}}, "sensing.heading_noise_deg: 90.0 is out of"),
    ({"sensing": {"delay_steps": 1.5}}, "sensing.delay_steps: expected an integer"),
    ({"sensing": {"dropout": 1.0}}, "sensing.dropout: 1.0 is out of range"),
    ({"sensing": {"noise": 0.1}}, "sensing.noise: unknown key"),
    ({"faults": {"qp_failure_rate": 1.5}}, "faults.qp_failure_rate: 1.5 is out of range"),
    ({"faults": {"rate": 0.1}}, "faults.rate: unknown key"),
    ({"true_object": {"mu_pusher": -0.1}}, "true_object.mu_pusher: -0.1 is out of range"),
    ({"true_object": {"mass": "heavy"}}, "true_object.mass: expected a number"),
    ({"true_object": {"colour": "red"}}, "true_object.colour: unknown key"),
    ({"true_object": {"pressure": "edges"}}, "true_object.pressure: 'edges' is not allowed"),
    ({"true_object": 3}, "true_object: expected a table"),
    ({"disturbances": [{"object_shift": [0, 0.03, 0]}]}, "disturbances[0].time: required"),
    ({"disturbances": [{"time": 1.0, "object_shift": [0, 0.03, 0]},
                       {"time": 2.0, "object_shift": [0, 0.03]}]},
     "disturbances[1].object_shift: expected a list of 3 numbers"),
    ({"disturbances": [{"time": 1.0, "object_shift": [0, 3.0, 0]}]},
     "disturbances[0].object_shift[1]: 3.0 is out of range"),
    ({"disturbances": [{"time": 99.0, "object_shift": [0, 0.03, 0]}]},
     "disturbances[0].time: 99.0 s is after the end of the run"),
    ({"disturbances": {"time": 1.0}}, "disturbances: expected a list"),
    ({"seed": -1}, "seed: -1 is out of range"),
    ({"seed": 1.5}, "seed: expected an integer"),
    ({"controller": {"friction_margin": 0.0}}, "controller.friction_margin: 0.0 is out"),
])
def test_each_section_is_validated_and_errors_name_the_field(section, says) -> None:
    msg = _error(_doc(**section))
    assert msg.startswith(says.split(":")[0] + ":"), msg
    assert says in msg, msg


def test_sections_parse_with_their_units_and_true_object_merges_with_object() -> None:
    sc = scenario_from_dict(_doc(
        seed=7, true_object={"mu_pusher": 0.2, "mass": 3.0},
        sensing={"position_noise": 0.005, "heading_noise_deg": 0.5, "delay_steps": 1,
                 "dropout": 0.05},
        disturbances=[{"time": 5.0, "object_shift": [0.0, 0.03, 0.0]}],
        faults={"qp_failure_rate": 0.1}))
    assert sc.seed == 7
    assert sc.object.mu_pusher == 0.3 and sc.object.mass == 2.0
    po = sc.plant_object
    assert (po.mu_pusher, po.mass, po.mu_ground, po.size) == (0.2, 3.0, 0.5, (0.3, 0.3))
    assert sc.sensing.delay_steps == 1 and sc.sensing.heading_noise_deg == 0.5
    assert sc.disturbances[0].object_shift == (0.0, 0.03, 0.0)
    assert sc.faults.qp_failure_rate == 0.1
    plain = scenario_from_dict(_doc())
    assert plain.seed == 0 and plain.plant_object is plain.object
    assert not plain.sensing.active and not plain.faults.active and plain.disturbances == ()


# ----------------------------------------------------------------------------- the channel
def _meas(k: int) -> Measurement:
    return Measurement(t=0.1 * k, robot_pose=np.array([0.01 * k, -0.02 * k, 0.001 * k]),
                       robot_velocity=np.array([0.1, 0.0]),
                       object_pose=np.array([0.4 + 0.01 * k, 0.03 * k, 0.002 * k]))


def test_noise_statistics_come_from_the_seed() -> None:
    s = SensingSettings(position_noise=0.005, heading_noise_deg=0.5)
    n = 4000
    ch = MeasurementChannel(s, random_streams(11)[0])
    truth = _meas(3)
    got = np.array([np.r_[(m := ch(truth)).robot_pose, m.object_pose] for _ in range(n)])
    dev = got - np.r_[truth.robot_pose, truth.object_pose]
    sig = np.array([0.005, 0.005, math.radians(0.5)] * 2)
    assert np.all(np.abs(dev.std(axis=0) / sig - 1.0) < 0.05)      # 1.1 % is one σ at n = 4000
    assert np.all(np.abs(dev.mean(axis=0)) < 4.0 * sig / math.sqrt(n))
    assert abs(np.corrcoef(dev[:, 0], dev[:, 3])[0, 1]) < 0.06      # robot and package independent
    again = MeasurementChannel(s, random_streams(11)[0])
    assert np.array_equal(np.r_[again(truth).robot_pose], got[0, :3])
    other = MeasurementChannel(s, random_streams(12)[0])
    assert not np.array_equal(np.r_[other(truth).robot_pose], got[0, :3])


@pytest.mark.parametrize("delay", [1, 3])
def test_delay_delivers_the_sample_exactly_k_periods_old_stamped_now(delay: int) -> None:
    ch = MeasurementChannel(SensingSettings(delay_steps=delay), random_streams(0)[0])
    for k in range(10):
        m = ch(_meas(k))
        src = _meas(max(0, k - delay))
        assert m.t == pytest.approx(0.1 * k)                 # the controller's clock is now
        assert np.array_equal(m.robot_pose, src.robot_pose)
        assert np.array_equal(m.object_pose, src.object_pose)
        assert ch.age == min(k, delay)


def test_dropout_repeats_the_last_delivered_measurement() -> None:
    ch = MeasurementChannel(SensingSettings(dropout=0.3), random_streams(5)[0])
    last = None
    repeats = 0
    n = 2000
    for k in range(n):
        m = ch(_meas(k))
        if np.array_equal(m.robot_pose, _meas(k).robot_pose):
            assert ch.age == 0
        else:
            repeats += 1
            assert last is not None and np.array_equal(m.robot_pose, last.robot_pose)
            assert np.array_equal(m.object_pose, last.object_pose) and ch.age > 0
        last = m
    assert repeats == ch.dropped
    assert abs(repeats / n - 0.3) < 0.035                   # 3.4 σ of a binomial at n = 2000


def test_fault_injector_rate_and_seed() -> None:
    inj = QPFaultInjector(0.1, random_streams(3)[1])
    hits = [inj() for _ in range(5000)]
    assert inj.injected == sum(hits) and abs(np.mean(hits) - 0.1) < 0.013   # 3 σ
    with pytest.raises(ValueError, match="rate"):
        QPFaultInjector(1.2, random_streams(3)[1])


# ----------------------------------------------------------------- closed loop, both plants
@pytest.mark.parametrize("plant", PLANTS)
def test_noise_in_the_log_has_the_scenarios_sigma_and_metrics_stay_true(plant: str) -> None:
    res = simulate(scenario_from_dict(_doc(plant, sensing={"position_noise": 0.004,
                                                           "heading_noise_deg": 0.4})))
    log = res.log
    for a, b, sig in (("meas_robot_x", "robot_x", 0.004), ("meas_obj_y", "obj_y", 0.004),
                      ("meas_robot_theta", "robot_theta", math.radians(0.4))):
        dev = log[a] - log[b]
        assert abs(dev.std() / sig - 1.0) < 0.2, (a, dev.std())  # 121 samples: ±6.5 % is 1 σ
    # the logged poses are the plant's, not the noisy ones
    fm = res.final_measurement
    assert np.array_equal(fm.object_pose, [log["obj_x"][-1], log["obj_y"][-1],
                                           log["obj_theta"][-1]])


@pytest.mark.parametrize("plant", PLANTS)
def test_delay_in_closed_loop_shifts_the_delivered_poses_by_k_steps(plant: str) -> None:
    log = simulate(scenario_from_dict(_doc(plant, duration=6.0,
                                           sensing={"delay_steps": 2}))).log
    for col in ("robot_x", "robot_y", "obj_x", "obj_theta"):
        assert np.array_equal(log[f"meas_{col}"][2:], log[col][:-2]), col
        assert np.all(log[f"meas_{col}"][:2] == log[col][0])
    assert list(log["meas_age"][:4]) == [0, 1, 2, 2]


@pytest.mark.parametrize("plant", PLANTS)
def test_dropout_in_closed_loop_repeats_the_last_pose(plant: str) -> None:
    res = simulate(scenario_from_dict(_doc(plant, duration=8.0, sensing={"dropout": 0.25})))
    log = res.log
    fresh = log["meas_robot_x"] == log["robot_x"]
    stale = np.nonzero(~fresh)[0]
    assert stale.size == res.summary["perturbations"]["dropped_measurements"]
    assert 0.13 < stale.size / len(fresh) < 0.37               # 81 draws at 25 %: ±3 σ
    assert np.array_equal(log["meas_robot_x"][stale], log["meas_robot_x"][stale - 1])
    assert np.array_equal(log["meas_obj_y"][stale], log["meas_obj_y"][stale - 1])


@pytest.mark.parametrize("plant", PLANTS)
def test_a_shove_moves_the_true_package_by_the_given_amount(plant: str) -> None:
    shift = [0.01, 0.03, 0.02]
    base = simulate(scenario_from_dict(_doc(plant, duration=6.0)))
    hit = simulate(scenario_from_dict(_doc(plant, duration=6.0, disturbances=[
        {"time": 4.0, "object_shift": shift}])))
    k = int(np.searchsorted(base.log["t"], 4.0 - 1e-9))
    a, b = base.log, hit.log
    for col in ("obj_x", "obj_y", "obj_theta", "robot_x"):
        assert np.array_equal(a[col][:k], b[col][:k]), col    # identical until the shove
    moved = np.array([b["obj_x"][k] - a["obj_x"][k], b["obj_y"][k] - a["obj_y"][k],
                      b["obj_theta"][k] - a["obj_theta"][k]])
    # forward and sideways, away from the bumper: moved exactly, contact then lost at that step
    assert np.allclose(moved, shift, atol=1e-9)
    assert b["gap"][k] > 0.005 and b["robot_x"][k] == a["robot_x"][k]
    assert hit.summary["perturbations"]["disturbances_applied"][0]["t"] == pytest.approx(4.0)


def test_a_quasistatic_shove_into_the_bumper_is_pushed_back_out() -> None:
    robot = RobotParams()
    with QuasiStaticPlant(robot, ObjectParams(), 0.1) as plant:
        m0 = plant.reset()
        m1 = plant.displace_object((-0.02, 0.03, 0.0))         # into the bumper and along it
        rel = m1.object_pose - m0.object_pose
        assert rel[0] == pytest.approx(0.0, abs=1e-8) and rel[1] == pytest.approx(0.03)
        m2 = plant.displace_object((0.0, -0.03, 0.1))          # turn it: a corner touches
        assert m2.object_pose[2] == pytest.approx(0.1)
        assert m2.object_pose[1] == pytest.approx(m0.object_pose[1], abs=2e-3)
        from pushmpc.geometry import bumper_gap
        gap, _ = bumper_gap(m2.robot_pose, m2.object_pose, (0.3, 0.3), 0.25, 0.4)
        assert abs(gap) < 1e-9


def test_a_mujoco_shove_sets_the_package_at_rest_and_contacts_resolve() -> None:
    with MujocoPlant(RobotParams(), ObjectParams(), 0.1) as plant:
        m0 = plant.reset()
        m1 = plant.displace_object((0.0, 0.03, 0.0))
        assert np.allclose(m1.object_pose - m0.object_pose, [0.0, 0.03, 0.0], atol=1e-12)
        g = plant.geometry
        assert np.all(plant.data.qvel[g.package_qvel:g.package_qvel + 3] == 0.0)
        for _ in range(5):
            m = plant.step((0.0, 0.0))
        assert np.allclose(m.object_pose, m1.object_pose, atol=5e-4)   # stays where it was put


@pytest.mark.parametrize("shift", [(-0.02, 0.03, 0.0), (-0.02, -0.03, 0.0), (-0.03, 0.0, 0.1),
                                   (-0.03, 0.0, -0.1)])
def test_a_mujoco_shove_into_the_bumper_is_pushed_back_out_not_expelled(shift) -> None:
    """The package cannot be shoved into the robot: it ends touching the bumper (MuJoCo's signed
    distance ≥ −1 mm), its sideways part and turn kept, and stays there at rest instead of
    being expelled by the soft contact (which sent it off at metres per second)."""
    import mujoco

    with MujocoPlant(RobotParams(), ObjectParams(), 0.1) as plant:
        m0 = plant.reset()
        m1 = plant.displace_object(shift)
        rel = m1.object_pose - m0.object_pose
        # out along the bumper's normal; a turned box along its own face's normal (≈ 2 mm aside)
        assert rel[1] == pytest.approx(shift[1], abs=1e-6 if shift[2] == 0.0 else 3e-3)
        assert rel[2] == pytest.approx(shift[2], abs=1e-9)
        g, ft = plant.geometry, np.zeros(6)
        for pusher in g.pusher_geoms:
            assert mujoco.mj_geomDistance(plant.model, plant.data, g.package_box, pusher, 0.0,
                                          ft) >= -1e-3
        # a turned box touches with a corner, further forward than the square one
        assert (0.0 if shift[2] == 0.0 else 0.005) - 1e-3 <= rel[0] <= 0.03
        for _ in range(5):
            m = plant.step((0.0, 0.0))
        assert np.allclose(m.object_pose, m1.object_pose, atol=1e-3)


@pytest.mark.parametrize("plant", PLANTS)
def test_true_object_changes_the_plant_not_the_controller(plant: str) -> None:
    doc = _doc(plant, duration=10.0, length=1.0, true_object={"mu_pusher": 0.12, "mass": 3.0})
    doc["task"]["segments"] = [{"kind": "line", "length": 0.6},
                               {"kind": "arc", "radius": 1.6, "angle_deg": 30.0}]
    sc = scenario_from_dict(doc)
    ctrl = make_controller(sc)
    assert ctrl.mu_pusher == 0.3
    assert ctrl.limit_surface.f_max == pytest.approx(0.5 * 2.0 * 9.81, rel=1e-3)
    with make_plant(sc) as p:
        if plant == "mujoco":
            import mujoco

            m = p.model
            bumper = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_PAIR, n)
                      for n in ("bumper_package", "chassis_package")]
            assert min(bumper) >= 0
            assert m.pair_friction[bumper, 0] == pytest.approx(0.12)
            assert m.body_mass[p.geometry.package_body] == pytest.approx(3.0)
        else:
            assert p.obj.mu_pusher == 0.12 and p.obj.mass == 3.0
    doc_paper = copy.deepcopy(doc)
    doc_paper["controller"] = dict(PAPER)
    doc_nom = copy.deepcopy(doc_paper)
    del doc_nom["true_object"]
    slip_true = simulate(scenario_from_dict(doc_paper)).summary["max_lateral_slip_m"]
    slip_nom = simulate(scenario_from_dict(doc_nom)).summary["max_lateral_slip_m"]
    # the arc needs |ω/v| = 0.4/1.55: sticking at μ = 0.3 (MuJoCo's soft contact creeps a few
    # mm at 86 % of the limit) but sliding at 0.12
    assert slip_nom < 0.01 and slip_true > 0.05


@pytest.mark.parametrize("plant", PLANTS)
def test_injected_qp_failures_trigger_the_fallbacks_at_the_rate(plant: str) -> None:
    res = simulate(scenario_from_dict(_doc(plant, duration=15.0, length=1.5, phi=0.1,
                                           faults={"qp_failure_rate": 0.2})))
    log, s = res.log, res.summary
    injected = log["solver_status"] == "injected_failure"
    assert injected.sum() == s["perturbations"]["injected_qp_failures"] == s["qp_failures"]
    assert abs(injected.mean() - 0.2) < 0.11                   # 151 draws: ±3.4 σ
    assert set(log["status"][injected]) <= {"fallback-shift", "fallback-brake"}
    assert "fallback-shift" in set(log["status"][injected])
    assert s["final_position_error_m"] < 0.02


@pytest.mark.filterwarnings("ignore:All-NaN slice")  # no solve: max_push_slack is NaN
def test_every_solve_failing_brakes_the_robot_to_rest() -> None:
    res = simulate(scenario_from_dict(_doc(duration=8.0, faults={"qp_failure_rate": 1.0})))
    st = res.log["status"]
    assert (st == "solved").sum() == 0 and "fallback-brake" in set(st)
    assert abs(res.log["robot_v"][-1]) < 1e-9


def test_faults_are_never_enabled_unless_asked() -> None:
    sc = scenario_from_dict(_doc())
    assert make_controller(sc).fault_injector is None
    res = simulate(sc)
    assert set(res.log["solver_status"]) == {"solved"} and "perturbations" not in res.summary


ALL = {"true_object": {"mu_pusher": 0.25},
       "sensing": {"position_noise": 0.003, "heading_noise_deg": 0.3, "delay_steps": 1,
                   "dropout": 0.1},
       "disturbances": [{"time": 4.0, "object_shift": [0.0, 0.02, 0.0]}],
       "faults": {"qp_failure_rate": 0.1}}


@pytest.mark.parametrize("plant", PLANTS)
def test_same_seed_same_run_other_seed_other_run(plant: str) -> None:
    def run(seed: int) -> dict[str, np.ndarray]:
        return simulate(scenario_from_dict(_doc(plant, duration=6.0, seed=seed, **ALL))).log
    a, b, c = run(4), run(4), run(5)
    for col in ("robot_x", "obj_y", "meas_obj_y", "cmd_omega", "status"):
        assert np.array_equal(a[col], b[col]), col
    assert not np.array_equal(a["meas_obj_y"], c["meas_obj_y"])
    assert not np.array_equal(a["status"], c["status"])


def test_metrics_use_the_true_poses_even_under_large_noise() -> None:
    res = simulate(scenario_from_dict(_doc(duration=14.0, sensing={"position_noise": 0.05})))
    log, s = res.log, res.summary
    true_err = math.hypot(log["obj_x"][-1] - log["ref_obj_x"][-1],
                          log["obj_y"][-1] - log["ref_obj_y"][-1])
    seen_err = math.hypot(log["meas_obj_x"][-1] - log["ref_obj_x"][-1],
                          log["meas_obj_y"][-1] - log["ref_obj_y"][-1])
    fm = res.final_measurement.object_pose
    assert s["final_position_error_m"] == pytest.approx(true_err, abs=1e-15)
    assert true_err == pytest.approx(math.hypot(fm[0] - log["ref_obj_x"][-1],
                                                fm[1] - log["ref_obj_y"][-1]), abs=1e-15)
    assert abs(seen_err - true_err) > 0.01     # what the controller saw was far off


# ----------------------------------------------------------------------------- the robust default
CURVE = [{"kind": "line", "length": 1.0}, {"kind": "arc", "radius": 2.0, "angle_deg": 60.0},
         {"kind": "line", "length": 0.5}]


@pytest.mark.parametrize(("case", "sections"), [
    ("line, μ_pusher × 0.6", {"true_object": {"mu_pusher": 0.18}}),
    ("curve, μ_pusher × 0.6", {"true_object": {"mu_pusher": 0.18}, "curve": True}),
    ("line, 3 cm shove", {"disturbances": [{"time": 8.0, "object_shift": [0.0, 0.03, 0.0]}]}),
])
def test_the_default_controller_holds_where_the_papers_method_fails(case, sections) -> None:
    sections = dict(sections)
    curve = sections.pop("curve", False)
    doc = _doc(duration=30.0, length=2.5, phi=0.1, **sections)
    if curve:
        doc["task"]["segments"] = CURVE
    default = simulate(scenario_from_dict(doc)).summary
    doc["controller"] = dict(PAPER)
    paper = simulate(scenario_from_dict(doc)).summary
    assert default["final_position_error_m"] <= 0.02, case
    assert default["contact_lost_s"] <= 1.0, case
    assert paper["final_position_error_m"] > 0.02, case


def test_the_papers_method_is_two_settings_away() -> None:
    d = MPCSettings()
    paper = MPCSettings(**PAPER)
    assert d != paper
    from dataclasses import replace
    assert replace(d, **PAPER) == paper


def test_a_goal_tasks_controllers_get_the_injected_faults_too() -> None:
    """The task builds a controller per manoeuvre; the driver hands each the injector."""
    sc = scenario_from_dict({"name": "g", "duration": 300.0, "seed": 2,
                             "task": {"goal": [1.65, 0.15, 3.14159]},
                             "faults": {"qp_failure_rate": 0.3}})
    seen: list[str] = []

    class Enough(Exception):
        pass

    def count(_m: Measurement, step: Any) -> None:
        seen.append(step.solver_status)
        if len(seen) == 200:
            raise Enough

    with pytest.raises(Enough):
        simulate(sc, progress=count)
    rate = seen.count("injected_failure") / len(seen)
    assert abs(rate - 0.3) < 0.1                               # 200 draws: ±3 σ
