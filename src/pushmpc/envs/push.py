"""``PushEnv``: the pushing task as a Gymnasium environment (``pushmpc/Push-v0``).

The robot pushes a package along the scenario's path; the agent chooses the paper's input
``u = (a, ε)`` (linear and angular acceleration), so the LTV-MPC is a drop-in baseline.

Action
    ``Box(−1, 1, (2,), float64)``: ``(a / a_max, ε / ε_max)`` with the robot's limits
    ``a_max = robot.max_accel``, ``ε_max = robot.max_ang_accel`` (values outside are clipped).
    Timing as in the controller (:mod:`pushmpc.interfaces`): the velocity command ``(v, ω)``
    applied during ``[t_k, t_k + T_s)`` was formed at the previous step; the action at ``t_k``
    integrates it, ``v ← v + T_s a``, ``ω ← ω + T_s ε`` (clamped to the speed limits), and the
    new command applies from ``t_{k+1}``. Feeding the controller's ``u[k]`` therefore reproduces
    :func:`pushmpc.simulate` (a test checks the trajectories agree).
Observation
    ``Box(−inf, inf, (19,), float64)``, the entries named in :data:`OBS_NAMES` (SI units):
    the robot's tracking error ``e = (e_x, e_y, e_θ, e_v, e_ω)`` (paper eq. (errordef), formed
    like the controller's from the measured pose and the commanded velocity); the package pose in
    the robot frame Σ_r ``(p_x, p_y, θ_o − θ_r)``; the measured velocity ``(v, ω)``; the
    commanded velocity; the reference's ``(v_d, ω_d, v̇_d, ω̇_d)``; and the package's error
    against its own reference, in the reference's frame ``(x, y, θ)``.
Reward
    ``exp(−(‖p_o − p_o,d‖ / reward_scale)²) − action_cost · ‖action‖²`` per step: at most 1, so
    losing the package (which ends the episode) only forfeits reward.
Termination and truncation
    ``terminated`` when the package is lost from the bumper (gap above ``lost_gap`` or no
    overlap with the bumper's width); ``truncated`` when ``duration`` has passed (the
    scenario's, ``duration / T_s`` steps: the same horizon as ``pushmpc run``).
Info
    ``is_success`` (package within ``success_tol`` of its reference and on the bumper),
    ``position_error`` [m], ``gap`` [m], ``t``, the world-frame measurement ``robot_pose``,
    ``robot_velocity``, ``object_pose`` (:attr:`PushEnv.measurement` gives it as a
    :class:`~pushmpc.interfaces.Measurement`, what the MPC baseline takes), ``command``, and
    after a reset ``params``: the drawn object parameters and offsets.
Randomness
    ``reset(seed=…)`` seeds ``self.np_random`` (and the spaces); every random draw —
    :class:`Uncertainty`: friction, mass, package offset on the bumper, initial error — comes
    from it. The plants are deterministic, so equal seeds give equal episodes.
Rendering
    ``render_mode="rgb_array"``: top-down frames from the MuJoCo plant's offscreen recorder
    (:class:`pushmpc.plants.render.Recorder`); with the quasi-static plant a MuJoCo model of the
    same robot and package is posed at the measured poses and rendered.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from pushmpc.geometry import bumper_gap, relative_pose
from pushmpc.interfaces import Measurement, Plant
from pushmpc.model.robot import tracking_error, wrap_angle
from pushmpc.scenario import Scenario, ScenarioError, load_scenario, scenario_from_dict

__all__ = ["DEFAULT_SCENARIO", "OBS_NAMES", "PushEnv", "Uncertainty"]

OBS_NAMES = (
    "e_x", "e_y", "e_theta", "e_v", "e_omega",
    "rel_x", "rel_y", "rel_theta",
    "v", "omega",
    "cmd_v", "cmd_omega",
    "ref_v", "ref_omega", "ref_dv", "ref_domega",
    "obj_err_x", "obj_err_y", "obj_err_theta",
)
"""Names of the observation's entries, in order (units: m, rad, m/s, rad/s, m/s², rad/s²)."""

#: The default task of ``pushmpc/Push-v0``: a 2 m straight push at 0.15 m/s, the robot starting
#: 0.1 m to the side of its reference (the paper's straight-line study, shortened).
DEFAULT_SCENARIO: dict[str, Any] = {
    "name": "gym-push-line",
    "plant": "quasistatic",
    "duration": 18.0,
    "task": {"speed": 0.15, "ramp_time": 3.0, "initial_error": [0.0, 0.1, 0.0, 0.0, 0.0],
             "segments": [{"kind": "line", "length": 2.0}]},
}


@dataclass(frozen=True)
class Uncertainty:
    """Ranges drawn uniformly at each reset (from the environment's ``np_random``).

    Friction and mass are scaled relative to the scenario's values; offsets are added to them.
    A range ``(x, x)`` fixes the value; :meth:`none` draws nothing.
    """

    mu_ground_scale: tuple[float, float] = (0.8, 1.2)
    """Factor on ``object.mu_ground`` (package–floor friction)."""
    mu_pusher_scale: tuple[float, float] = (0.8, 1.2)
    """Factor on ``object.mu_pusher`` (bumper–package friction)."""
    mass_scale: tuple[float, float] = (0.8, 1.2)
    """Factor on ``object.mass``."""
    object_offset: tuple[float, float] = (-0.03, 0.03)
    """Added to ``task.object_offset``: the package's lateral offset on the bumper [m]."""
    lateral_error: tuple[float, float] = (-0.1, 0.1)
    """Added to the initial error's ``e_y`` [m]."""
    heading_error: tuple[float, float] = (-0.05, 0.05)
    """Added to the initial error's ``e_θ`` [rad]."""

    @classmethod
    def none(cls) -> Uncertainty:
        """No randomness: every episode starts from the scenario as written."""
        return cls((1.0, 1.0), (1.0, 1.0), (1.0, 1.0), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0))

    def draw(self, rng: np.random.Generator, sc: Scenario) -> tuple[Scenario, dict[str, float]]:
        """The scenario with one draw applied, and the drawn values."""
        def u(range_: tuple[float, float]) -> float:
            lo, hi = range_
            return float(lo) if lo == hi else float(rng.uniform(lo, hi))

        obj = sc.object
        obj = replace(obj, mu_ground=obj.mu_ground * u(self.mu_ground_scale),
                      mu_pusher=obj.mu_pusher * u(self.mu_pusher_scale),
                      mass=obj.mass * u(self.mass_scale))
        e0 = list(sc.task.initial_error)
        e0[1] += u(self.lateral_error)
        e0[2] += u(self.heading_error)
        task = replace(sc.task, object_offset=sc.task.object_offset + u(self.object_offset),
                       initial_error=tuple(e0))  # type: ignore[arg-type]
        drawn = {"mu_ground": obj.mu_ground, "mu_pusher": obj.mu_pusher, "mass": obj.mass,
                 "object_offset": task.object_offset, "initial_e_y": e0[1],
                 "initial_e_theta": e0[2]}
        return replace(sc, object=obj, task=task), drawn


def _scenario(scenario: Scenario | str | Path | dict[str, Any] | None) -> Scenario:
    if scenario is None:
        return scenario_from_dict(DEFAULT_SCENARIO)
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, dict):
        return scenario_from_dict(scenario)
    return load_scenario(scenario)


class PushEnv(gym.Env[NDArray[np.float64], NDArray[np.float64]]):
    """Push a package along the scenario's path by choosing ``(a, ε)`` (module docstring).

    Parameters
    ----------
    scenario:
        A path-task :class:`~pushmpc.scenario.Scenario`, a TOML file, a dict in the file's
        layout, or None for :data:`DEFAULT_SCENARIO`.
    plant:
        ``"quasistatic"`` or ``"mujoco"``; None: the scenario's.
    uncertainty:
        What :meth:`reset` draws; None: :class:`Uncertainty` defaults, ``Uncertainty.none()``
        for the scenario as written.
    render_mode:
        None or ``"rgb_array"``.
    success_tol, lost_gap, reward_scale, action_cost:
        [m], [m], [m], [-]: see the module docstring.
    width, height:
        Rendered frame size [pixels].
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}  # noqa: RUF012

    def __init__(self, scenario: Scenario | str | Path | dict[str, Any] | None = None, *,
                 plant: str | None = None, uncertainty: Uncertainty | None = None,
                 render_mode: str | None = None, success_tol: float = 0.01,
                 lost_gap: float = 0.05, reward_scale: float = 0.05, action_cost: float = 0.01,
                 width: int = 480, height: int = 360) -> None:
        sc = _scenario(scenario)
        if plant is not None:
            sc = replace(sc, plant=plant)
        if sc.plant not in ("quasistatic", "mujoco"):
            raise ScenarioError(f"plant: {sc.plant!r} is not allowed; choose quasistatic or "
                                "mujoco")
        if sc.task.goal is not None:
            raise ScenarioError("task.goal: PushEnv follows a path; give [[task.segments]]")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: {render_mode!r} is not supported; use 'rgb_array' "
                             "or None")
        from pushmpc.simulation import path_reference

        self.scenario = sc
        """The nominal scenario (what a controller is designed for)."""
        self.uncertainty = Uncertainty() if uncertainty is None else uncertainty
        self.render_mode = render_mode
        self.success_tol, self.lost_gap = float(success_tol), float(lost_gap)
        self.reward_scale, self.action_cost = float(reward_scale), float(action_cost)
        self._size = (width, height)
        self.reference = path_reference(sc)
        self.Ts = float(sc.controller.Ts)
        self.max_steps = round(sc.duration / self.Ts)
        rb = sc.robot
        self._u_max = np.array([rb.max_accel, rb.max_ang_accel])
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float64)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(len(OBS_NAMES),),
                                            dtype=np.float64)
        self.metadata = {**self.metadata, "render_fps": 1.0 / self.Ts}
        self._plant: Plant | None = None
        self._viewer: Any = None
        self._recorder: Any = None
        self._episode: Scenario = sc
        self._meas: Measurement | None = None
        self._cmd = (0.0, 0.0)
        self._k = 0

    # ------------------------------------------------------------------ helpers
    @property
    def command(self) -> tuple[float, float]:
        """The velocity command ``(v, ω)`` applied during the next step."""
        return self._cmd

    @property
    def measurement(self) -> Measurement | None:
        """The last measurement (world frame): what the MPC baseline's ``step`` takes."""
        return self._meas

    @property
    def plant(self) -> Plant | None:
        """The current episode's plant (None before the first reset)."""
        return self._plant

    def action_from_input(self, u: tuple[float, float] | NDArray[np.float64]
                          ) -> NDArray[np.float64]:
        """The action for the input ``u = (a, ε)`` [m/s², rad/s²] (e.g. a controller's)."""
        return np.asarray(u, dtype=np.float64) / self._u_max

    def _errors(self, m: Measurement) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                                NDArray[np.float64], NDArray[np.float64]]:
        XI, V = self.reference.robot(np.array([m.t]))
        xi_d, v = XI[0], V[0]
        e = tracking_error(np.array([*m.robot_pose, *self._cmd]), xi_d)
        d = self.reference.d
        c, s = math.cos(xi_d[2]), math.sin(xi_d[2])
        od = np.array([xi_d[0] + d * c, xi_d[1] + d * s, xi_d[2] - self.reference.alpha])
        dx, dy = m.object_pose[0] - od[0], m.object_pose[1] - od[1]
        oe = np.array([c * dx + s * dy, -s * dx + c * dy,
                       float(wrap_angle(m.object_pose[2] - od[2]))])
        return e, v, oe, od

    def _observe(self, m: Measurement) -> tuple[NDArray[np.float64], dict[str, Any], bool]:
        e, v, oe, _ = self._errors(m)
        rel = relative_pose(m.robot_pose, m.object_pose)
        obs = np.concatenate([e, rel, m.robot_velocity, self._cmd, v, oe]).astype(np.float64)
        sc = self._episode
        gap, overlap = bumper_gap(m.robot_pose, m.object_pose, sc.object.size,
                                  sc.robot.bumper_offset, sc.robot.bumper_width)
        lost = not (gap <= self.lost_gap and overlap > 0.0)
        pos_err = float(math.hypot(oe[0], oe[1]))
        info = {"is_success": bool(pos_err <= self.success_tol and not lost),
                "position_error": pos_err, "t": m.t, "robot_pose": m.robot_pose.copy(),
                "robot_velocity": m.robot_velocity.copy(), "object_pose": m.object_pose.copy(),
                "command": np.array(self._cmd), "gap": gap}
        return obs, info, lost

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[NDArray[np.float64], dict[str, Any]]:
        """Start an episode: draw the uncertainty, build the plant, return the first
        observation. ``options`` is not used."""
        super().reset(seed=seed)
        if seed is not None:
            self.action_space.seed(seed)
            self.observation_space.seed(seed)
        from pushmpc.simulation import make_plant

        self._episode, drawn = self.uncertainty.draw(self.np_random, self.scenario)
        if self._plant is not None:
            self._plant.close()
        self._plant = make_plant(self._episode)
        self._meas = self._plant.reset()
        e0 = self._episode.task.initial_error
        _, v0 = self.reference.robot(np.array([0.0]))
        self._cmd = (float(v0[0, 0] + e0[3]), float(v0[0, 1] + e0[4]))
        self._k = 0
        if self._recorder is not None:
            self._recorder[1].reset_view()
        obs, info, _ = self._observe(self._meas)
        info["params"] = drawn
        return obs, info

    def step(self, action: NDArray[np.float64]
             ) -> tuple[NDArray[np.float64], SupportsFloat, bool, bool, dict[str, Any]]:
        """Apply the current command for one period, then integrate it with ``action``."""
        if self._plant is None or self._meas is None:
            raise RuntimeError("call reset() first")
        act = np.clip(np.asarray(action, dtype=np.float64).reshape(2), -1.0, 1.0)
        if not np.all(np.isfinite(act)):
            raise ValueError(f"action must be finite, got {action!r}")
        a, eps = (float(x) for x in act * self._u_max)
        self._meas = self._plant.step(self._cmd)
        rb, Ts = self._episode.robot, self.Ts
        v, w = self._cmd
        self._cmd = (min(max(v + Ts * a, -rb.max_speed), rb.max_speed),
                     min(max(w + Ts * eps, -rb.max_turn_rate), rb.max_turn_rate))
        self._k += 1
        obs, info, lost = self._observe(self._meas)
        pos = info["position_error"]
        reward = math.exp(-(pos / self.reward_scale) ** 2) - self.action_cost * float(act @ act)
        truncated = self._k >= self.max_steps and not lost
        return obs, reward, lost, truncated, info

    def render(self) -> NDArray[np.uint8] | None:  # type: ignore[override]
        """A top-down ``(H, W, 3)`` frame (``render_mode="rgb_array"``), else None."""
        if self.render_mode != "rgb_array":
            return None
        if self._plant is None or self._meas is None:
            raise RuntimeError("call reset() before render()")
        os.environ.setdefault("MUJOCO_GL", "egl")  # headless, before MuJoCo is first imported
        import mujoco

        from pushmpc.plants.mujoco_plant import MujocoPlant
        from pushmpc.plants.render import Recorder

        plant = self._plant
        if isinstance(plant, MujocoPlant):
            model, data = plant.model, plant.data
        else:  # pose a MuJoCo model of the same robot and package at the measured poses
            if self._viewer is None:
                sc = self._episode
                self._viewer = MujocoPlant(sc.robot, sc.object, self.Ts, sc.mujoco)
            view = self._viewer
            model, data, g = view.model, view.data, view.geometry
            m = self._meas
            th = float(m.robot_pose[2])
            data.qpos[g.base_qpos:g.base_qpos + 3] = (m.robot_pose[0], m.robot_pose[1],
                                                      self._episode.robot.wheel_radius)
            data.qpos[g.base_qpos + 3:g.base_qpos + 7] = (math.cos(th / 2), 0.0, 0.0,
                                                          math.sin(th / 2))
            data.qpos[g.package_qpos:g.package_qpos + 3] = m.object_pose
            mujoco.mj_forward(model, data)
        if self._recorder is None or self._recorder[0] is not model:
            if self._recorder is not None:
                self._recorder[1].close()
            w, h = self._size
            self._recorder = (model, Recorder(model, width=w, height=h, min_span=1.5))
        frame: NDArray[np.uint8] = self._recorder[1].capture(data)
        return frame

    def close(self) -> None:
        """Free the plant and the renderer (safe to call twice)."""
        if self._recorder is not None:
            self._recorder[1].close()
            self._recorder = None
        for p in (self._plant, self._viewer):
            if p is not None:
                p.close()
        self._plant = self._viewer = None
        self._meas = None
