"""The Gymnasium environment: API checker, the MPC as a drop-in policy, seeding, termination."""

import math
import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import pushmpc  # noqa: E402
from pushmpc.envs import ENV_ID, OBS_NAMES, PushEnv, Uncertainty  # noqa: E402
from pushmpc.scenario import ScenarioError, scenario_from_dict  # noqa: E402

SHORT = {
    "name": "gym-test", "plant": "quasistatic", "duration": 6.0,
    "task": {"speed": 0.15, "ramp_time": 2.0, "initial_error": [0.0, 0.08, 0.0, 0.0, 0.0],
             "segments": [{"kind": "line", "length": 0.6}]},
}


@pytest.fixture(autouse=True)
def _quiet_bounds():
    with warnings.catch_warnings():  # the observation is unbounded on purpose
        warnings.filterwarnings("ignore", message=".*Box observation space (min|max)imum")
        yield


def test_registered_and_passes_env_checker():
    from gymnasium.utils.env_checker import check_env

    env = gym.make(ENV_ID)
    assert env.spec.id == "pushmpc/Push-v0"
    inner = env.unwrapped
    assert isinstance(inner, PushEnv)
    assert inner.observation_space.shape == (len(OBS_NAMES),)
    check_env(inner)
    env.close()


def test_env_checker_with_rendering():
    from gymnasium.utils.env_checker import check_env

    env = gym.make(ENV_ID, scenario=SHORT, render_mode="rgb_array", width=160,
                   height=120).unwrapped
    check_env(env)
    env.reset(seed=3)
    f0 = env.render()
    assert f0.shape == (120, 160, 3) and f0.dtype == np.uint8
    assert f0.std() > 5.0  # floor, robot and package, not a blank image
    for _ in range(30):
        env.step(np.array([1.0, 0.0]))
    f1 = env.render()
    assert np.abs(f1.astype(int) - f0.astype(int)).mean() > 0.5  # the scene moved
    env.close()
    env.close()


def test_mujoco_plant_renders_its_own_state():
    env = PushEnv(SHORT, plant="mujoco", render_mode="rgb_array", width=160, height=120,
                  uncertainty=Uncertainty.none())
    env.reset(seed=0)
    assert type(env.plant).__name__ == "MujocoPlant"
    env.step(np.zeros(2))
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.std() > 5.0
    env.close()


def _mpc_episode(env: PushEnv, sc) -> tuple[np.ndarray, list[float], dict]:
    ctrl = pushmpc.make_controller(sc)
    _, info = env.reset(seed=0)
    assert ctrl.command == env.command
    poses, rewards = [info["robot_pose"]], []
    while True:
        step = ctrl.step(env.measurement)
        # the env integrates exactly like the controller (to the scaling round-off)
        assert step.command == pytest.approx(env.command, rel=1e-12, abs=1e-15)
        _, r, term, trunc, info = env.step(env.action_from_input(step.inputs))
        poses.append(info["robot_pose"])
        rewards.append(r)
        if term or trunc:
            assert trunc and not term
            return np.array(poses), rewards, info


def test_mpc_inputs_reproduce_simulate():
    """Feeding the controller's u[k] as the action gives pushmpc.simulate's trajectory."""
    sc = scenario_from_dict(SHORT)
    env = PushEnv(sc, uncertainty=Uncertainty.none())
    poses, _, info = _mpc_episode(env, sc)
    res = pushmpc.simulate(sc)
    log = res.log
    ref = np.stack([log["robot_x"], log["robot_y"], log["robot_theta"]], axis=1)
    assert poses.shape == ref.shape == (61, 3)
    np.testing.assert_allclose(poses, ref, atol=1e-9)
    # the same final package error as the run's summary
    assert info["position_error"] == pytest.approx(res.summary["final_position_error_m"],
                                                   abs=1e-9)


def test_observation_and_reward_follow_their_definitions():
    sc = scenario_from_dict(SHORT)
    env = PushEnv(sc, uncertainty=Uncertainty.none(), reward_scale=0.05, action_cost=0.01)
    obs, info = env.reset()
    o = dict(zip(OBS_NAMES, obs, strict=True))
    # e(0) is the scenario's initial error; the package touches the bumper, centred
    assert o["e_y"] == pytest.approx(0.08, abs=1e-12)
    assert o["rel_x"] == pytest.approx(sc.robot.bumper_offset + 0.15, abs=1e-12)
    assert o["rel_y"] == pytest.approx(0.0, abs=1e-12)
    # the package is 0.08 m left of its reference (robot reference shifted by e_y)
    assert o["obj_err_y"] == pytest.approx(0.08, abs=1e-12)
    a = np.array([0.5, -0.25])
    obs, r, *_, info = env.step(a)
    assert r == pytest.approx(math.exp(-(info["position_error"] / 0.05) ** 2)
                              - 0.01 * float(a @ a), abs=1e-12)
    # one step of (a, ε) = (0.5 a_max, −0.25 ε_max) from rest
    rb = sc.robot
    o = dict(zip(OBS_NAMES, obs, strict=True))
    assert o["cmd_v"] == pytest.approx(0.1 * 0.5 * rb.max_accel, abs=1e-15)
    assert o["cmd_omega"] == pytest.approx(-0.1 * 0.25 * rb.max_ang_accel, abs=1e-15)
    # out-of-range actions are clipped to the limits
    before = env.command
    env.step(np.array([7.0, -7.0]))
    assert env.command[0] == pytest.approx(before[0] + 0.1 * rb.max_accel, abs=1e-15)
    assert env.command[1] == pytest.approx(before[1] - 0.1 * rb.max_ang_accel, abs=1e-15)


def test_seeding_draws_uncertainty_from_np_random():
    env = PushEnv(SHORT)
    o1, i1 = env.reset(seed=11)
    o2, i2 = env.reset(seed=11)
    _, i3 = env.reset(seed=12)
    assert i1["params"] == i2["params"] and np.array_equal(o1, o2)
    assert i1["params"] != i3["params"]
    nominal = scenario_from_dict(SHORT).object
    u = Uncertainty()
    draws = [env.reset(seed=s)[1]["params"] for s in range(40)]
    mg = np.array([d["mu_ground"] for d in draws]) / nominal.mu_ground
    assert u.mu_ground_scale[0] <= mg.min() and mg.max() <= u.mu_ground_scale[1]
    assert mg.max() - mg.min() > 0.2  # it is drawn, not fixed
    off = np.array([d["object_offset"] for d in draws])
    assert off.min() < -0.01 and off.max() > 0.01 and np.abs(off).max() <= 0.03
    # the draw reaches the plant: the package starts offset on the bumper
    obs, info = env.reset(seed=5)
    assert obs[OBS_NAMES.index("rel_y")] == pytest.approx(info["params"]["object_offset"],
                                                          abs=1e-12)


def test_terminated_when_the_package_is_lost():
    env = PushEnv(SHORT, uncertainty=Uncertainty.none(), lost_gap=0.05)
    env.reset(seed=0)
    steps = 0
    while steps < 200:
        _, _, term, trunc, info = env.step(np.array([-1.0, 0.0]))  # back away
        steps += 1
        if term:
            break
    assert term and not trunc and not info["is_success"]
    assert info["gap"] > 0.05
    assert 1 < steps < env.max_steps


def test_truncated_by_the_time_limit_with_success():
    env = PushEnv(uncertainty=Uncertainty.none())  # the registered default: a 2 m line
    sc = env.scenario
    _, rewards, info = _mpc_episode(env, sc)
    assert len(rewards) == env.max_steps == 180
    assert env.measurement.t == pytest.approx(sc.duration)
    assert info["position_error"] < 0.01 and info["is_success"]
    # the same run with a 1 mm tolerance is not a success
    env = PushEnv(sc, uncertainty=Uncertainty.none(), success_tol=1e-4)
    _, _, info = _mpc_episode(env, sc)
    assert not info["is_success"]


def test_goal_tasks_are_refused():
    with pytest.raises(ScenarioError, match=r"task\.goal"):
        PushEnv({"task": {"goal": [1.0, 0.0, 0.0]}})


def test_observation_is_the_same_in_a_rotated_room():
    """The observation is formed in the robot's and the reference's frames: the same task
    started at heading 0.9 rad (the whole problem rotated about the start) gives the same
    observations step by step, the package's error 0.08 m to the left in the reference's frame
    (in world axes it would be (−0.063, 0.050))."""
    rotated = {**SHORT, "task": {**SHORT["task"], "start": [0.3, -0.2, 0.9]}}
    envs = [PushEnv(scenario_from_dict(d), uncertainty=Uncertainty.none())
            for d in (SHORT, rotated)]
    obs = [env.reset()[0] for env in envs]
    o = dict(zip(OBS_NAMES, obs[1], strict=True))
    assert o["obj_err_x"] == pytest.approx(0.0, abs=1e-12)
    assert o["obj_err_y"] == pytest.approx(0.08, abs=1e-12)
    np.testing.assert_allclose(obs[1], obs[0], atol=1e-12)
    rng = np.random.default_rng(3)
    for _ in range(25):
        a = rng.uniform(-0.6, 0.6, 2)
        obs = [env.step(a)[0] for env in envs]
        np.testing.assert_allclose(obs[1], obs[0], atol=1e-8)


def test_example_mpc_policy_is_the_papers_method():
    """examples/gym_push.py: "mpc" is the paper's controller (object feedback off, although the
    default is on) and so differs from "mpc-object-feedback" on the same seeded episode."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "examples" / "gym_push.py"
    spec = importlib.util.spec_from_file_location("gym_push_example", path)
    assert spec is not None and spec.loader is not None
    ex = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ex)
    env = PushEnv(scenario_from_dict(SHORT), uncertainty=Uncertainty())
    paper, ours = (ex.run_episode(env, 1, p) for p in ("mpc", "mpc-object-feedback"))
    assert paper["return"] != ours["return"]
    assert abs(paper["final_error_m"] - ours["final_error_m"]) > 1e-6
