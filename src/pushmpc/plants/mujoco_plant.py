"""MuJoCo physics plant: a Pioneer 3-DX with a flat bumper pushing a box across a floor.

The model is the MJCF pair ``assets/pioneer3dx.xml`` (robot) and ``assets/scene.xml`` (floor,
package, camera), edited at load time through :class:`mujoco.MjSpec` so that every value of the
scenario's :class:`~pushmpc.scenario.RobotSpec`, :class:`~pushmpc.scenario.ObjectSpec` and
:class:`~pushmpc.scenario.MujocoSpec` is honoured. The plant is a physical model in its own right:
it shares no code with the controller's prediction model. ``scene.xml`` explains the physics
choices (Euler integrator, explicit bumper–package contact pairs, the package's floor friction as
dry friction of 4 support points in 16 directions each instead of a MuJoCo contact).

What the plant does per control period (``scenario.controller.Ts``), like a Pioneer 3-DX taking
``cmd_vel`` over ROS (paper, Section "Simulations"):

1. clamp the command to ``|v| ≤ robot.max_speed`` and ``|ω| ≤ robot.max_turn_rate``;
2. ramp the velocity setpoints towards it at ``robot.max_accel`` and ``robot.max_ang_accel``
   (the P3-DX firmware ramps its setpoints at TransAccel/RotAccel, ARIA ``p3dx.p``), one ramp
   increment per physics step;
3. convert to wheel speeds ``(v ∓ ω b/2)/r`` (left, right) and feed them to the wheel speed servos:
   proportional torque ``kv (target − speed)``, ``kv = mujoco.wheel_kv``, plus an integral term
   ``ki ∫ (target − speed) dt`` (the P3-DX's motor controller is a PID; ``ki = 0`` gives the pure
   velocity servo), the sum saturated at ``±mujoco.wheel_torque``;
4. integrate ``Ts / mujoco.timestep`` physics steps;
5. return what the robot would measure: its pose and ``(v, ω)`` (from the base body), and the
   package pose ``(x, y, yaw)``.

Set ``MUJOCO_GL`` before MuJoCo is imported (this module sets ``egl`` if it is unset, for headless
offscreen rendering); a value set by the user wins.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushmpc.model.limit_surface import GRAVITY, rectangle_polar_moment
from pushmpc.model.robot import wrap_angle
from pushmpc.plants.base import Measurement
from pushmpc.scenario import MujocoSpec, ObjectSpec, RobotSpec, Scenario

if TYPE_CHECKING:
    from pushmpc.plants.render import Recorder

__all__ = [
    "DEFAULT_WHEEL_KI",
    "MujocoPlant",
    "PlantGeometry",
    "assets_dir",
    "build_model",
    "support_points",
]

# --- Fixed geometry of the Pioneer 3-DX body (datasheet values, see assets/pioneer3dx.xml) ---
_CHASSIS_HALF_LENGTH = 0.455 / 2.0  # datasheet body length 455 mm
_CHASSIS_HALF_WIDTH = 0.135  # body between the wheels (overall 381 mm incl. wheels)
_CHASSIS_BOTTOM = 0.060  # ground clearance [m] (modelling choice)
_CHASSIS_TOP = 0.237  # datasheet body height 237 mm
_BUMPER_THICKNESS = 0.02  # [m]
_BUMPER_BOTTOM = 0.010  # bumper spans 10 mm ... 100 mm above the floor
_BUMPER_TOP = 0.100
_CASTER_RADIUS = 0.0375  # 75 mm caster wheel (modelling choice)
_CASTER_X = -0.19  # caster position behind the axle [m]
_WHEEL_HALF_WIDTH = 0.0235  # 47 mm tyre width (visual geom and wheel inertia)
_WHEEL_MASS_FRACTION = 0.05  # each drive wheel; the rest is the chassis
_BUMPER_MASS_FRACTION = 0.02  # the floating bumper plate
_COM_X = -0.04  # chassis centre of mass behind the axle [m]
_COM_HEIGHT = 0.15  # chassis centre of mass above the floor [m]
_BODY_INERTIA_BOX = (0.455, 0.381, 0.18)  # box whose inertia approximates the chassis [m]
_N_SUPPORT = 4  # support points of the package
_N_DIRECTIONS = 16  # dry-friction directions per support point (must match scene.xml)
_ANCHOR_DISTANCE = 1000.0  # friction tendon anchors [m]: direction drift 1 mrad per metre moved

_SETTLE_TIME = 0.2  # settling of the contacts after reset [s]

#: Integral gain of the wheel speed servos [N·m/rad]: integral time kv/ki = 50 ms with the default
#: kv = 20 N·m·s/rad, fast against the 0.1 s control period, slow against the ~2 ms velocity loop.
DEFAULT_WHEEL_KI = 400.0


def assets_dir() -> Path:
    """Folder holding ``scene.xml`` and ``pioneer3dx.xml``."""
    return Path(str(resources.files("pushmpc") / "assets"))


def support_points(obj: ObjectSpec) -> NDArray[np.float64]:
    """The four support points ``(4, 2)`` [m] of the package in its own frame, each carrying
    ``m g / 4``.

    Four points at the same distance ``ρ`` from the centre give a pure-torque friction limit
    ``μ m g ρ`` and a pure-force limit ``μ m g``.

    * ``"uniform"``: ``ρ = (1/A) ∬ |r| dA``, the footprint's mean distance from its centre, so the
      two limits are those of uniform pressure (:meth:`pushmpc.model.limit_surface.LimitSurface.
      rectangle`); the points keep the footprint's aspect ratio. For a square of side ``a`` they
      are the corners of a square of half-side ``0.3826 a / √2`` (DESIGN.md §3).
    * ``"corners"``: the footprint's corners (a rigid box on a flat floor, torque limit
      ``μ m g √(L² + W²)/2``).
    """
    length, width = obj.size
    if obj.pressure == "corners":
        ax, ay = 0.5 * length, 0.5 * width
    else:
        rho = rectangle_polar_moment(length, width) / (length * width)
        scale = rho / (0.5 * math.hypot(length, width))
        ax, ay = 0.5 * length * scale, 0.5 * width * scale
    return np.array([[ax, ay], [-ax, ay], [-ax, -ay], [ax, -ay]])


@dataclass(frozen=True)
class PlantGeometry:
    """Ids and addresses of the model elements the plant reads and writes."""

    base_body: int
    package_body: int
    base_qpos: int
    """qpos address of the robot's free joint (position, then quaternion)."""
    base_qvel: int
    package_qpos: int
    """qpos address of the package's planar joints (x, y, yaw)."""
    package_qvel: int
    wheel_qpos: tuple[int, int]
    """qpos addresses of the left and right wheel hinges."""
    wheel_ctrl: tuple[int, int, int, int]
    """Actuators: left P, right P, left I, right I (all take the wheel's target speed)."""
    integral_act: tuple[int, int]
    """act addresses of the left and right integral actuators (their reference angles)."""
    package_box: int
    pusher_geoms: frozenset[int]


def _set_box_inertial(body: mujoco.MjsBody, mass: float, dims: tuple[float, float, float],
                      pos: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
    """Explicit inertia of a solid box ``dims`` (full side lengths) [kg, m]."""
    lx, ly, lz = dims
    body.mass = mass
    body.ipos = list(pos)
    body.inertia = [mass / 12.0 * (ly**2 + lz**2), mass / 12.0 * (lx**2 + lz**2),
                    mass / 12.0 * (lx**2 + ly**2)]
    body.explicitinertial = True


def _edit_robot(spec: mujoco.MjSpec, robot: RobotSpec, mj: MujocoSpec,
                wheel_ki: float) -> None:
    r, b = robot.wheel_radius, robot.wheel_separation
    base = spec.body("base")
    base.pos = [0.0, 0.0, r]
    m_wheel = _WHEEL_MASS_FRACTION * robot.mass
    m_bumper = _BUMPER_MASS_FRACTION * robot.mass
    _set_box_inertial(base, robot.mass - 2.0 * m_wheel - m_bumper, _BODY_INERTIA_BOX,
                      (_COM_X, 0.0, _COM_HEIGHT - r))

    front = min(_CHASSIS_HALF_LENGTH, robot.bumper_offset - _BUMPER_THICKNESS)
    front = max(front, -_CHASSIS_HALF_LENGTH + 0.05)
    back = -_CHASSIS_HALF_LENGTH
    chassis = spec.geom("chassis")
    chassis.size = [0.5 * (front - back), _CHASSIS_HALF_WIDTH,
                    0.5 * (_CHASSIS_TOP - _CHASSIS_BOTTOM)]
    chassis.pos = [0.5 * (front + back), 0.0, 0.5 * (_CHASSIS_TOP + _CHASSIS_BOTTOM) - r]
    top = spec.geom("top_plate")
    top.pos = [top.pos[0], 0.0, _CHASSIS_TOP - r + top.size[2]]

    bumper = spec.geom("bumper")
    bumper.size = [0.5 * _BUMPER_THICKNESS, 0.5 * robot.bumper_width,
                   0.5 * (_BUMPER_TOP - _BUMPER_BOTTOM)]
    bumper.pos = [robot.bumper_offset - 0.5 * _BUMPER_THICKNESS, 0.0,
                  0.5 * (_BUMPER_TOP + _BUMPER_BOTTOM) - r]
    _set_box_inertial(spec.body("bumper"), m_bumper,
                      (_BUMPER_THICKNESS, robot.bumper_width, _BUMPER_TOP - _BUMPER_BOTTOM),
                      tuple(bumper.pos))

    caster = spec.geom("caster")
    caster.size = [_CASTER_RADIUS, 0.0, 0.0]
    caster.pos = [_CASTER_X, 0.0, _CASTER_RADIUS - r]

    i_axis = 0.5 * m_wheel * r**2
    i_other = m_wheel * (3.0 * r**2 + (2.0 * _WHEEL_HALF_WIDTH) ** 2) / 12.0
    for side, sign in (("left", 1.0), ("right", -1.0)):
        wheel = spec.body(f"{side}_wheel")
        wheel.pos = [0.0, sign * 0.5 * b, 0.0]
        wheel.mass = m_wheel
        wheel.ipos = [0.0, 0.0, 0.0]
        wheel.inertia = [i_other, i_axis, i_other]
        wheel.explicitinertial = True
        spec.geom(f"{side}_wheel").size = [r, 0.0, 0.0]
        spec.geom(f"{side}_wheel_visual").size = [r, _WHEEL_HALF_WIDTH, 0.0]
        spec.actuator(f"{side}_wheel").gainprm[0] = mj.wheel_kv
        spec.actuator(f"{side}_wheel").biasprm[2] = -mj.wheel_kv
        integral = spec.actuator(f"{side}_wheel_int")
        integral.gainprm[0] = wheel_ki
        integral.biasprm[1] = -wheel_ki
        joint = spec.joint(f"{side}_wheel")
        joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE
        joint.actfrcrange = [-mj.wheel_torque, mj.wheel_torque]


def _edit_package(spec: mujoco.MjSpec, obj: ObjectSpec) -> None:
    length, width = obj.size
    h = obj.height
    body = spec.body("package")
    body.pos = [0.0, 0.0, 0.5 * h]
    _set_box_inertial(body, obj.mass, (length, width, h))
    box = spec.geom("package_box")
    box.size = [0.5 * length, 0.5 * width, 0.5 * h]
    box.friction = [obj.mu_pusher, box.friction[1], box.friction[2]]
    # The bumper-package contacts are explicit pairs: their friction is used as given.
    for name in ("bumper_package", "chassis_package"):
        pair = spec.pair(name)
        pair.friction = [obj.mu_pusher, obj.mu_pusher, *pair.friction[2:]]
        # A zero friction coefficient is a frictionless contact: condim 1.
        pair.condim = 3 if obj.mu_pusher > 0 else 1
    # Floor friction: _N_SUPPORT points x _N_DIRECTIONS dry-friction tendons (see scene.xml).
    # The mean over directions of sum_k |cos(phi_k - psi)| is 2 n / pi: with this frictionloss
    # each point's sliding friction averages mu_ground m g / 4 over all directions.
    fl = obj.mu_ground * obj.mass * GRAVITY / _N_SUPPORT * math.pi / (2.0 * _N_DIRECTIONS)
    for i, (x, y) in enumerate(support_points(obj)):
        spec.site(f"support{i}").pos = [float(x), float(y), -0.5 * h]
        for k in range(_N_DIRECTIONS):
            spec.tendon(f"friction{i}_{k}").frictionloss = fl
            phi = (k + i / _N_SUPPORT) * math.pi / _N_DIRECTIONS
            spec.site(f"anchor{i}_{k}").pos = [_ANCHOR_DISTANCE * math.cos(phi),
                                               _ANCHOR_DISTANCE * math.sin(phi), 0.0]


def build_model(scenario: Scenario, wheel_ki: float = DEFAULT_WHEEL_KI) -> mujoco.MjModel:
    """Compile the scene for ``scenario`` (robot, package and physics options).

    ``wheel_ki`` [N·m/rad] is the integral gain of the wheel speed servos (0: proportional only).
    """
    if not wheel_ki >= 0:
        raise ValueError(f"wheel_ki must be >= 0, got {wheel_ki!r}")
    spec = mujoco.MjSpec.from_file(str(assets_dir() / "scene.xml"))
    _edit_robot(spec, scenario.robot, scenario.mujoco, wheel_ki)
    _edit_package(spec, scenario.object)
    mj = scenario.mujoco
    spec.option.timestep = mj.timestep
    spec.option.iterations = mj.iterations
    spec.option.noslip_iterations = mj.noslip_iterations
    return spec.compile()


def _geometry(model: mujoco.MjModel) -> PlantGeometry:
    def oid(kind: mujoco.mjtObj, name: str) -> int:
        i = mujoco.mj_name2id(model, kind, name)
        if i < 0:
            raise ValueError(f"scene has no {kind.name} named {name!r}")
        return int(i)

    def jnt(name: str) -> int:
        return oid(mujoco.mjtObj.mjOBJ_JOINT, name)

    def act(name: str) -> int:
        return oid(mujoco.mjtObj.mjOBJ_ACTUATOR, name)

    geom = mujoco.mjtObj.mjOBJ_GEOM
    base_j, pkg_j = jnt("base_free"), jnt("package_x")
    return PlantGeometry(
        base_body=oid(mujoco.mjtObj.mjOBJ_BODY, "base"),
        package_body=oid(mujoco.mjtObj.mjOBJ_BODY, "package"),
        base_qpos=int(model.jnt_qposadr[base_j]), base_qvel=int(model.jnt_dofadr[base_j]),
        package_qpos=int(model.jnt_qposadr[pkg_j]), package_qvel=int(model.jnt_dofadr[pkg_j]),
        wheel_qpos=(int(model.jnt_qposadr[jnt("left_wheel")]),
                    int(model.jnt_qposadr[jnt("right_wheel")])),
        wheel_ctrl=(act("left_wheel"), act("right_wheel"), act("left_wheel_int"),
                    act("right_wheel_int")),
        integral_act=(int(model.actuator_actadr[act("left_wheel_int")]),
                      int(model.actuator_actadr[act("right_wheel_int")])),
        package_box=oid(geom, "package_box"),
        pusher_geoms=frozenset({oid(geom, "bumper"), oid(geom, "chassis")}),
    )


def _yaw_quat(theta: float) -> NDArray[np.float64]:
    return np.array([math.cos(0.5 * theta), 0.0, 0.0, math.sin(0.5 * theta)])


def _quat_yaw(q: NDArray[np.float64]) -> float:
    w, x, y, z = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


class MujocoPlant:
    """The MuJoCo plant (implements :class:`pushmpc.plants.base.Plant`).

    Parameters
    ----------
    render:
        Record offscreen frames (``frames``) with :class:`pushmpc.plants.render.Recorder`.
    width, height:
        Frame size [pixels].
    fps:
        Frames per simulated second; ``None`` records one frame per control step.
    camera:
        ``"track"`` (top-down, following the midpoint of robot and package) or the name of a
        camera of the scene (``"overview"``).
    wheel_ki:
        Integral gain of the wheel speed servos [N·m/rad]; ``0`` leaves the proportional servo
        ``kv = mujoco.wheel_kv`` alone, which droops by ``torque / kv`` under load (about 1.3 %
        of the speed when pushing the default package straight, 7 % of the turn rate when
        turning with it).
    """

    name = "mujoco"

    def __init__(self, *, render: bool = False, width: int = 640, height: int = 480,
                 fps: float | None = None, camera: str = "track",
                 wheel_ki: float = DEFAULT_WHEEL_KI) -> None:
        if fps is not None and not fps > 0:
            raise ValueError(f"fps must be > 0 or None, got {fps!r}")
        if not wheel_ki >= 0:
            raise ValueError(f"wheel_ki must be >= 0, got {wheel_ki!r}")
        self._render = render
        self._width, self._height, self._fps, self._camera = width, height, fps, camera
        self._wheel_ki = float(wheel_ki)
        self._cache: dict[tuple[RobotSpec, ObjectSpec, MujocoSpec], mujoco.MjModel] = {}
        self._model: mujoco.MjModel | None = None
        self._data: mujoco.MjData | None = None
        self._geo: PlantGeometry | None = None
        self._scenario: Scenario | None = None
        self._recorder: Recorder | None = None
        self._frames: list[NDArray[np.uint8]] = []
        self._nsub = 1
        self._k = 0
        self._v_set = 0.0
        self._w_set = 0.0
        self._next_frame = 0
        self._next_frame_sub = 0

    # ------------------------------------------------------------------ properties
    @property
    def model(self) -> mujoco.MjModel:
        """The compiled model of the current scenario (after :meth:`reset`)."""
        if self._model is None:
            raise RuntimeError("call reset() first")
        return self._model

    @property
    def data(self) -> mujoco.MjData:
        """The simulation state (after :meth:`reset`); read it, do not step it."""
        if self._data is None:
            raise RuntimeError("call reset() first")
        return self._data

    @property
    def geometry(self) -> PlantGeometry:
        """Ids of the model elements the plant uses."""
        if self._geo is None:
            raise RuntimeError("call reset() first")
        return self._geo

    @property
    def frames(self) -> list[NDArray[np.uint8]]:
        """Recorded frames ``(H, W, 3)`` uint8 since the last reset (empty without ``render``)."""
        return self._frames

    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        return self._nsub

    # ------------------------------------------------------------------ protocol
    def reset(self, scenario: Scenario, robot_pose: ArrayLike,
              object_pose: ArrayLike) -> Measurement:
        """Build (or reuse) the model, place robot (at rest) and package, settle the contacts.

        ``robot_pose`` is the axle centre and heading ``(x, y, θ)``; ``object_pose`` the package
        centre and heading. The contacts settle for 0.2 s with the wheels servoed to rest; then the
        clock is set to 0 and the first measurement returned.
        """
        rp = np.asarray(robot_pose, dtype=float).reshape(3)
        op = np.asarray(object_pose, dtype=float).reshape(3)
        mj = scenario.mujoco
        ratio = scenario.controller.Ts / mj.timestep
        nsub = round(ratio)
        if nsub < 1 or abs(nsub - ratio) > 1e-6 * ratio:
            raise ValueError(
                f"controller.Ts ({scenario.controller.Ts}) must be a whole multiple of "
                f"mujoco.timestep ({mj.timestep})")
        key = (scenario.robot, scenario.object, scenario.mujoco)
        model = self._cache.get(key)
        if model is None:
            model = build_model(scenario, self._wheel_ki)
            self._cache[key] = model
        if model is not self._model:
            self._close_recorder()
            self._model = model
            self._data = mujoco.MjData(model)
            self._geo = _geometry(model)
        m, d, g = self._model, self._data, self._geo
        assert m is not None and d is not None and g is not None
        self._scenario = scenario
        self._nsub = nsub

        mujoco.mj_resetData(m, d)
        d.qpos[g.base_qpos:g.base_qpos + 3] = (rp[0], rp[1], scenario.robot.wheel_radius)
        d.qpos[g.base_qpos + 3:g.base_qpos + 7] = _yaw_quat(rp[2])
        d.qpos[g.package_qpos:g.package_qpos + 3] = op
        d.ctrl[:] = 0.0
        mujoco.mj_forward(m, d)
        mujoco.mj_step(m, d, nstep=round(_SETTLE_TIME / mj.timestep))
        d.time = 0.0
        self._k = 0
        self._v_set = 0.0
        self._w_set = 0.0
        self._frames = []
        self._next_frame = 0
        if self._render:
            if self._recorder is None:
                from pushmpc.plants.render import Recorder

                self._recorder = Recorder(m, width=self._width, height=self._height,
                                          camera=self._camera)
            self._recorder.reset_view()
            self._capture_due(0)
        return self._measure()

    def step(self, v: float, omega: float) -> Measurement:
        """Apply the velocity command ``(v, ω)`` [m/s, rad/s] for one control period."""
        sc, m, d, g = self._scenario, self._model, self._data, self._geo
        if sc is None or m is None or d is None or g is None:
            raise RuntimeError("call reset() first")
        if not (math.isfinite(v) and math.isfinite(omega)):
            raise ValueError(f"command must be finite, got v={v!r}, omega={omega!r}")
        rb = sc.robot
        dt = m.opt.timestep
        v_t = min(max(float(v), -rb.max_speed), rb.max_speed)
        w_t = min(max(float(omega), -rb.max_turn_rate), rb.max_turn_rate)
        dv_max, dw_max = rb.max_accel * dt, rb.max_ang_accel * dt
        half_b_over_r = 0.5 * rb.wheel_separation / rb.wheel_radius
        inv_r = 1.0 / rb.wheel_radius
        base = self._k * self._nsub
        i = 0
        while i < self._nsub:
            if self._v_set != v_t or self._w_set != w_t:
                # Ramp the setpoints one increment per physics step.
                dv = v_t - self._v_set
                self._v_set = v_t if abs(dv) <= dv_max else self._v_set + math.copysign(dv_max, dv)
                dw = w_t - self._w_set
                self._w_set = w_t if abs(dw) <= dw_max else self._w_set + math.copysign(dw_max, dw)
                left = self._v_set * inv_r - self._w_set * half_b_over_r
                right = self._v_set * inv_r + self._w_set * half_b_over_r
                d.ctrl[g.wheel_ctrl[0]] = d.ctrl[g.wheel_ctrl[2]] = left
                d.ctrl[g.wheel_ctrl[1]] = d.ctrl[g.wheel_ctrl[3]] = right
                mujoco.mj_step(m, d)
                i += 1
            else:
                # Constant setpoints: step in one call up to the next frame (or the period end).
                j = self._nsub
                if self._recorder is not None:
                    j = min(j, max(self._next_frame_sub - base, i + 1))
                mujoco.mj_step(m, d, nstep=j - i)
                i = j
            if self._recorder is not None:
                self._capture_due(base + i)
        self._anti_windup()
        self._k += 1
        return self._measure()

    def close(self) -> None:
        """Release the renderer; the plant can be reset again afterwards."""
        self._close_recorder()

    # ------------------------------------------------------------------ extras
    def contact_force(self) -> float:
        """Sum of the normal forces [N] of the bumper/chassis–package contacts, now."""
        m, d, g = self._model, self._data, self._geo
        if m is None or d is None or g is None:
            raise RuntimeError("call reset() first")
        total = 0.0
        f6 = np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom[0]), int(c.geom[1])
            if (g1 == g.package_box and g2 in g.pusher_geoms) or (
                    g2 == g.package_box and g1 in g.pusher_geoms):
                mujoco.mj_contactForce(m, d, i, f6)
                total += float(f6[0])
        return total

    def measure(self) -> Measurement:
        """The current measurement (the same as the last :meth:`step` returned)."""
        return self._measure()

    # ------------------------------------------------------------------ internals
    def _measure(self) -> Measurement:
        sc, d, g = self._scenario, self._data, self._geo
        assert sc is not None and d is not None and g is not None
        qb = d.qpos[g.base_qpos:g.base_qpos + 7]
        th = _quat_yaw(qb[3:7])
        vel = d.qvel[g.base_qvel:g.base_qvel + 6]
        # Free joint: linear velocity of the body origin in Σ_w, angular velocity in the body frame.
        v = math.cos(th) * vel[0] + math.sin(th) * vel[1]
        rot = d.xmat[g.base_body].reshape(3, 3)
        omega = float(rot[2] @ vel[3:6])
        qo = d.qpos[g.package_qpos:g.package_qpos + 3]
        return Measurement(
            t=self._k * sc.controller.Ts,
            robot_pose=np.array([qb[0], qb[1], th]),
            robot_velocity=np.array([v, omega]),
            object_pose=np.array([qo[0], qo[1], float(wrap_angle(qo[2]))]),
        )

    def _anti_windup(self) -> None:
        """Clamp each integral servo's error to what the torque limit can use."""
        sc, d, g = self._scenario, self._data, self._geo
        assert sc is not None and d is not None and g is not None
        if self._wheel_ki <= 0:
            return
        lim = sc.mujoco.wheel_torque / self._wheel_ki
        for a, q in zip(g.integral_act, g.wheel_qpos, strict=True):
            e = d.act[a] - d.qpos[q]
            if abs(e) > lim:
                d.act[a] = d.qpos[q] + math.copysign(lim, e)

    def _frame_substep(self, n: int) -> int:
        """Global physics-step index of frame ``n``."""
        assert self._scenario is not None and self._model is not None
        if self._fps is None:
            return n * self._nsub
        return round(n / (self._fps * self._model.opt.timestep))

    def _capture_due(self, substep: int) -> None:
        rec, d = self._recorder, self._data
        assert rec is not None and d is not None
        while self._frame_substep(self._next_frame) <= substep:
            if self._frame_substep(self._next_frame) == substep:
                self._frames.append(rec.capture(d))
            self._next_frame += 1
        self._next_frame_sub = self._frame_substep(self._next_frame)

    def _close_recorder(self) -> None:
        if self._recorder is not None:
            self._recorder.close()
            self._recorder = None
