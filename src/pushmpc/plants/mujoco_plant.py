"""MuJoCo physics plant: a Pioneer 3-DX with a flat bumper pushing a box across a floor.

The model is the MJCF pair ``assets/pioneer3dx.xml`` (robot) and ``assets/scene.xml`` (floor,
package, camera), edited at construction through :class:`mujoco.MjSpec` so that every value of
:class:`~pushmpc.model.params.RobotParams`, :class:`~pushmpc.model.params.ObjectParams` and
:class:`~pushmpc.plants.settings.MujocoSettings` is honoured; the package's floor-friction
support points are generated here (:mod:`pushmpc.plants.mujoco_support`), not written out in the
XML. The plant is a physical model in its own right: it shares no code with the controller's
prediction model. ``scene.xml`` explains the physics choices (Euler integrator, explicit
bumper–package contact pairs, the package on planar joints with its floor friction from
fixed-normal-force support contacts following the exact Coulomb law of ``object.pressure``,
``com_offset`` and ``pressure_grid``).

What the plant does per control period ``Ts``, like a Pioneer 3-DX taking ``cmd_vel`` over ROS
(paper, Section "Simulations"):

1. clamp the command to ``|v| ≤ robot.max_speed`` and ``|ω| ≤ robot.max_turn_rate``;
2. ramp the velocity setpoints towards it at ``robot.max_accel`` and ``robot.max_ang_accel``
   (the P3-DX firmware ramps its setpoints at TransAccel/RotAccel, ARIA ``p3dx.p``), one ramp
   increment per physics step;
3. convert to wheel speeds ``(v ∓ ω b/2)/r`` (left, right) and feed them to the wheel speed servos:
   proportional torque ``kv (target − speed)``, ``kv = settings.wheel_kv``, plus an integral term
   ``ki ∫ (target − speed) dt`` (the P3-DX's motor controller is a PID; ``ki = 0`` gives the pure
   velocity servo), the sum saturated at ``±settings.wheel_torque``;
4. integrate ``Ts / settings.timestep`` physics steps;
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

from pushmpc.geometry import pose_ahead
from pushmpc.interfaces import Measurement
from pushmpc.model.params import ObjectParams, RobotParams
from pushmpc.model.robot import wrap_angle
from pushmpc.plants.mujoco_support import (
    SupportCells,
    add_support,
    calibrate_support,
    support_cells,
)
from pushmpc.plants.settings import MujocoSettings

if TYPE_CHECKING:
    from pushmpc.plants.render import Recorder

__all__ = [
    "DEFAULT_WHEEL_KI",
    "MujocoPlant",
    "PlantGeometry",
    "assets_dir",
    "build_model",
    "support_cells",
]

# --- Modelling constants of the Pioneer 3-DX body (see assets/pioneer3dx.xml) -----------------
# The body's length and height come from RobotParams (body_length, body_height; datasheet
# 455 x 381 x 237 mm); these are the shapes the datasheet does not give.
_CHASSIS_HALF_WIDTH = 0.135  # chassis box between the wheels (overall width incl. wheels: 381 mm)
_CHASSIS_BOTTOM = 0.060  # ground clearance [m] (modelling choice)
_CHASSIS_MIN_LENGTH = 0.05  # the chassis box keeps at least this length behind a short bumper [m]
_TOP_PLATE_INSET = 0.0275  # the visual top plate is this much shorter than the body at each end
_BUMPER_THICKNESS = 0.02  # [m]
_BUMPER_BOTTOM = 0.010  # bumper spans 10 mm ... 100 mm above the floor
_BUMPER_TOP = 0.100
_CASTER_RADIUS = 0.0375  # 75 mm caster wheel (modelling choice), touching the body's back end
_WHEEL_HALF_WIDTH = 0.0235  # 47 mm tyre width (visual geom and wheel inertia)
_WHEEL_MASS_FRACTION = 0.05  # each drive wheel; the rest is the chassis
_BUMPER_MASS_FRACTION = 0.02  # the floating bumper plate
_SHOVE_PENETRATION = 1e-3  # a shove leaving more penetration than this is undone [m]
_COM_X = -0.04  # chassis centre of mass behind the axle [m]
_COM_HEIGHT = 0.15  # chassis centre of mass above the floor [m]
_INERTIA_BOX_HEIGHT = 0.18  # height of the box (body length x body width) whose inertia
#                             approximates the chassis' [m]

_SETTLE_TIME = 0.2  # settling of the contacts after reset [s]

#: Integral gain of the wheel speed servos [N·m/rad]: integral time kv/ki = 50 ms with the default
#: kv = 20 N·m·s/rad, fast against the 0.1 s control period, slow against the ~2 ms velocity loop.
DEFAULT_WHEEL_KI = 400.0


def assets_dir() -> Path:
    """Folder holding ``scene.xml`` and ``pioneer3dx.xml``."""
    return Path(str(resources.files("pushmpc") / "assets"))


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


def _edit_robot(spec: mujoco.MjSpec, robot: RobotParams, settings: MujocoSettings,
                wheel_ki: float) -> None:
    r, b = robot.wheel_radius, robot.wheel_separation
    half_length = 0.5 * robot.body_length
    base = spec.body("base")
    base.pos = [0.0, 0.0, r]
    m_wheel = _WHEEL_MASS_FRACTION * robot.mass
    m_bumper = _BUMPER_MASS_FRACTION * robot.mass
    _set_box_inertial(base, robot.mass - 2.0 * m_wheel - m_bumper,
                      (robot.body_length, robot.body_width, _INERTIA_BOX_HEIGHT),
                      (_COM_X, 0.0, _COM_HEIGHT - r))

    # The chassis box ends behind the bumper plate (or at the body's front, if that is nearer).
    front = min(half_length, robot.bumper_offset - _BUMPER_THICKNESS)
    front = max(front, -half_length + _CHASSIS_MIN_LENGTH)
    back = -half_length
    chassis = spec.geom("chassis")
    chassis.size = [0.5 * (front - back), _CHASSIS_HALF_WIDTH,
                    0.5 * (robot.body_height - _CHASSIS_BOTTOM)]
    chassis.pos = [0.5 * (front + back), 0.0, 0.5 * (robot.body_height + _CHASSIS_BOTTOM) - r]
    top = spec.geom("top_plate")
    top.size = [half_length - _TOP_PLATE_INSET, top.size[1], top.size[2]]
    top.pos = [top.pos[0], 0.0, robot.body_height - r + top.size[2]]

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
    caster.pos = [-half_length + _CASTER_RADIUS, 0.0, _CASTER_RADIUS - r]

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
        spec.actuator(f"{side}_wheel").gainprm[0] = settings.wheel_kv
        spec.actuator(f"{side}_wheel").biasprm[2] = -settings.wheel_kv
        integral = spec.actuator(f"{side}_wheel_int")
        integral.gainprm[0] = wheel_ki
        integral.biasprm[1] = -wheel_ki
        joint = spec.joint(f"{side}_wheel")
        joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE
        joint.actfrcrange = [-settings.wheel_torque, settings.wheel_torque]


def _edit_package(spec: mujoco.MjSpec, obj: ObjectParams) -> SupportCells | None:
    length, width = obj.size
    h = obj.height
    body = spec.body("package")
    body.pos = [0.0, 0.0, 0.5 * h]
    # The contents' centre of mass sits above the centre of pressure (static equilibrium).
    cells = support_cells(obj)
    cop = cells.weights @ cells.points
    _set_box_inertial(body, obj.mass, (length, width, h), (float(cop[0]), float(cop[1]), 0.0))
    box = spec.geom("package_box")
    box.size = [0.5 * length, 0.5 * width, 0.5 * h]
    box.friction = [obj.mu_pusher, box.friction[1], box.friction[2]]
    # The bumper-package contacts are explicit pairs: their friction is used as given.
    for name in ("bumper_package", "chassis_package"):
        pair = spec.pair(name)
        pair.friction = [obj.mu_pusher, obj.mu_pusher, *pair.friction[2:]]
        # A zero friction coefficient is a frictionless contact: condim 1.
        pair.condim = 3 if obj.mu_pusher > 0 else 1
    # Floor friction (see scene.xml and plants.mujoco_support): support spheres on the bottom
    # face with fixed-normal-force elliptic floor contacts, calibrated after compiling.
    return add_support(spec, obj, cells)


def build_model(robot: RobotParams, obj: ObjectParams, settings: MujocoSettings | None = None,
                wheel_ki: float = DEFAULT_WHEEL_KI) -> mujoco.MjModel:
    """Compile the scene for ``robot``, ``obj`` and the physics ``settings`` (None: defaults).

    ``wheel_ki`` [N·m/rad] is the integral gain of the wheel speed servos (0: proportional only).
    """
    if not wheel_ki >= 0:
        raise ValueError(f"wheel_ki must be >= 0, got {wheel_ki!r}")
    settings = MujocoSettings() if settings is None else settings
    spec = mujoco.MjSpec.from_file(str(assets_dir() / "scene.xml"))
    _edit_robot(spec, robot, settings, wheel_ki)
    cells = _edit_package(spec, obj)
    spec.option.timestep = settings.timestep
    spec.option.iterations = settings.iterations
    spec.option.noslip_iterations = settings.noslip_iterations
    model = spec.compile()
    if cells is not None:
        calibrate_support(model, obj, cells)
    return model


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


def _pose(value: ArrayLike, what: str) -> NDArray[np.float64]:
    pose = np.asarray(value, dtype=float)
    if pose.shape != (3,) or not np.isfinite(pose).all():
        raise ValueError(f"{what} must be three finite numbers (x, y, θ), got {value!r}")
    return pose.copy()


class MujocoPlant:
    """The MuJoCo plant (implements :class:`pushmpc.interfaces.Plant`).

    The model is compiled at construction; :meth:`reset` places robot and package and must be
    called before :meth:`step`. Use it as a context manager (or call :meth:`close`) to free the
    renderer.

    Parameters
    ----------
    robot, obj:
        The robot and the pushed package.
    Ts:
        Control period [s]; a whole multiple of ``settings.timestep``.
    settings:
        Physics settings (None: :class:`~pushmpc.plants.settings.MujocoSettings` defaults).
    robot_pose:
        Axle centre and heading ``(x, y, θ)`` that :meth:`reset` uses by default.
    object_pose:
        Package centre and heading that :meth:`reset` uses by default; None: touching the bumper,
        centred on it, with the robot's heading.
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
        ``kv = settings.wheel_kv`` alone, which droops by ``torque / kv`` under load (about 1.3 %
        of the speed when pushing the default package straight, 7 % of the turn rate when
        turning with it).
    """

    name = "mujoco"

    def __init__(self, robot: RobotParams, obj: ObjectParams, Ts: float,
                 settings: MujocoSettings | None = None, *,
                 robot_pose: ArrayLike = (0.0, 0.0, 0.0), object_pose: ArrayLike | None = None,
                 render: bool = False, width: int = 640, height: int = 480,
                 fps: float | None = None, camera: str = "track",
                 wheel_ki: float = DEFAULT_WHEEL_KI) -> None:
        settings = MujocoSettings() if settings is None else settings
        if not (math.isfinite(Ts) and Ts > 0):
            raise ValueError(f"Ts must be > 0, got {Ts!r}")
        ratio = Ts / settings.timestep
        nsub = round(ratio)
        if nsub < 1 or abs(nsub - ratio) > 1e-6 * ratio:
            raise ValueError(
                f"the control period Ts ({Ts} s) must be a whole multiple of the physics "
                f"timestep settings.timestep ({settings.timestep} s); Ts / timestep = {ratio:g}")
        if fps is not None and not fps > 0:
            raise ValueError(f"fps must be > 0 or None, got {fps!r}")
        if not wheel_ki >= 0:
            raise ValueError(f"wheel_ki must be >= 0, got {wheel_ki!r}")
        self._robot, self._obj, self._settings = robot, obj, settings
        self._Ts = float(Ts)
        self._nsub = nsub
        self._robot_pose = _pose(robot_pose, "robot_pose")
        self._object_pose = (
            pose_ahead(self._robot_pose, robot.bumper_offset + 0.5 * obj.size[0])
            if object_pose is None else _pose(object_pose, "object_pose"))
        self._render = render
        self._width, self._height, self._fps, self._camera = width, height, fps, camera
        self._wheel_ki = float(wheel_ki)
        self._model = build_model(robot, obj, settings, self._wheel_ki)
        self._data = mujoco.MjData(self._model)
        self._geo = _geometry(self._model)
        self._recorder: Recorder | None = None
        self._frames: list[NDArray[np.uint8]] = []
        self._is_reset = False
        self._k = 0
        self._v_set = 0.0
        self._w_set = 0.0
        self._next_frame = 0
        self._next_frame_sub = 0

    # ------------------------------------------------------------------ properties
    @property
    def model(self) -> mujoco.MjModel:
        """The compiled model."""
        return self._model

    @property
    def data(self) -> mujoco.MjData:
        """The simulation state; read it, do not step it (tests may, after :meth:`reset`)."""
        return self._data

    @property
    def geometry(self) -> PlantGeometry:
        """Ids of the model elements the plant uses."""
        return self._geo

    @property
    def frames(self) -> list[NDArray[np.uint8]]:
        """Recorded frames ``(H, W, 3)`` uint8 since the last reset (empty without ``render``)."""
        return self._frames

    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        return self._nsub

    @property
    def Ts(self) -> float:
        """Control period [s]."""
        return self._Ts

    # ------------------------------------------------------------------ protocol
    def reset(self, robot_pose: ArrayLike | None = None,
              object_pose: ArrayLike | None = None) -> Measurement:
        """Place robot (at rest) and package, settle the contacts, return the first measurement.

        ``robot_pose`` is the axle centre and heading ``(x, y, θ)``, ``object_pose`` the package
        centre and heading; None takes the pose given at construction (for the package, the
        bumper-touching pose resolved then, from the construction-time robot pose). The contacts
        settle for 0.2 s with the wheels servoed to rest; then the clock is set to 0 and the
        first measurement returned.
        """
        rp = self._robot_pose if robot_pose is None else _pose(robot_pose, "robot_pose")
        op = self._object_pose if object_pose is None else _pose(object_pose, "object_pose")
        m, d, g = self._model, self._data, self._geo
        mujoco.mj_resetData(m, d)
        d.qpos[g.base_qpos:g.base_qpos + 3] = (rp[0], rp[1], self._robot.wheel_radius)
        d.qpos[g.base_qpos + 3:g.base_qpos + 7] = _yaw_quat(rp[2])
        d.qpos[g.package_qpos:g.package_qpos + 3] = op
        d.ctrl[:] = 0.0
        mujoco.mj_forward(m, d)
        mujoco.mj_step(m, d, nstep=round(_SETTLE_TIME / self._settings.timestep))
        d.time = 0.0
        self._k = 0
        self._v_set = 0.0
        self._w_set = 0.0
        self._frames = []
        self._next_frame = 0
        self._is_reset = True
        if self._render:
            if self._recorder is None:
                from pushmpc.plants.render import Recorder

                self._recorder = Recorder(m, width=self._width, height=self._height,
                                          camera=self._camera)
            self._recorder.reset_view()
            self._capture_due(0)
        return self._measure()

    def step(self, command: tuple[float, float]) -> Measurement:
        """Apply the velocity command ``(v, ω)`` [m/s, rad/s] for one control period."""
        if not self._is_reset:
            raise RuntimeError("call reset() first")
        v, omega = command
        v, omega = float(v), float(omega)
        if not (math.isfinite(v) and math.isfinite(omega)):
            raise ValueError(f"command must be finite, got v={v!r}, omega={omega!r}")
        rb, m, d, g = self._robot, self._model, self._data, self._geo
        dt = m.opt.timestep
        v_t = min(max(v, -rb.max_speed), rb.max_speed)
        w_t = min(max(omega, -rb.max_turn_rate), rb.max_turn_rate)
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
        """Release the renderer (safe to call twice); the plant can be reset again afterwards."""
        self._close_recorder()

    def __enter__(self) -> MujocoPlant:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ extras
    def contact_force(self) -> float:
        """Sum of the normal forces [N] of the bumper/chassis–package contacts, now."""
        m, d, g = self._model, self._data, self._geo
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

    def displace_object(self, delta: ArrayLike) -> Measurement:
        """Shove the package by ``(dx, dy, dθ)`` (world frame), at rest; contacts then resolve.

        A shove cannot put the package inside the robot: where the displaced package would
        penetrate the bumper or the chassis by more than ``_SHOVE_PENETRATION``, it is moved
        back out along the minimum translation (MuJoCo's signed distance between the two
        geoms), as the quasi-static plant does. Without this, the soft contact would expel a
        package pushed centimetres into the bumper at metres per second.
        """
        m, d, g = self._model, self._data, self._geo
        d.qpos[g.package_qpos:g.package_qpos + 3] += _pose(delta, "delta")
        d.qvel[g.package_qvel:g.package_qvel + 3] = 0.0
        mujoco.mj_forward(m, d)
        fromto = np.zeros(6)
        for _ in range(8):
            moved = False
            for pusher in sorted(g.pusher_geoms):
                dist = mujoco.mj_geomDistance(m, d, g.package_box, pusher, 0.0, fromto)
                if dist < -_SHOVE_PENETRATION:  # fromto: package point -> pusher point, |.| = -dist
                    d.qpos[g.package_qpos:g.package_qpos + 2] += fromto[3:5] - fromto[0:2]
                    mujoco.mj_forward(m, d)
                    moved = True
            if not moved:
                break
        return self.measure()

    def measure(self) -> Measurement:
        """The current measurement (the same as the last :meth:`step` returned)."""
        if not self._is_reset:
            raise RuntimeError("call reset() first")
        return self._measure()

    # ------------------------------------------------------------------ internals
    def _measure(self) -> Measurement:
        d, g = self._data, self._geo
        qb = d.qpos[g.base_qpos:g.base_qpos + 7]
        th = _quat_yaw(qb[3:7])
        vel = d.qvel[g.base_qvel:g.base_qvel + 6]
        # Free joint: linear velocity of the body origin in Σ_w, angular velocity in the body frame.
        v = math.cos(th) * vel[0] + math.sin(th) * vel[1]
        rot = d.xmat[g.base_body].reshape(3, 3)
        omega = float(rot[2] @ vel[3:6])
        qo = d.qpos[g.package_qpos:g.package_qpos + 3]
        return Measurement(
            t=self._k * self._Ts,
            robot_pose=np.array([qb[0], qb[1], th]),
            robot_velocity=np.array([v, omega]),
            object_pose=np.array([qo[0], qo[1], float(wrap_angle(qo[2]))]),
        )

    def _anti_windup(self) -> None:
        """Clamp each integral servo's error to what the torque limit can use."""
        if self._wheel_ki <= 0:
            return
        d, g = self._data, self._geo
        lim = self._settings.wheel_torque / self._wheel_ki
        for a, q in zip(g.integral_act, g.wheel_qpos, strict=True):
            e = d.act[a] - d.qpos[q]
            if abs(e) > lim:
                d.act[a] = d.qpos[q] + math.copysign(lim, e)

    def _frame_substep(self, n: int) -> int:
        """Global physics-step index of frame ``n``."""
        if self._fps is None:
            return n * self._nsub
        return round(n / (self._fps * self._model.opt.timestep))

    def _capture_due(self, substep: int) -> None:
        rec, d = self._recorder, self._data
        assert rec is not None
        while self._frame_substep(self._next_frame) <= substep:
            if self._frame_substep(self._next_frame) == substep:
                self._frames.append(rec.capture(d))
            self._next_frame += 1
        self._next_frame_sub = self._frame_substep(self._next_frame)

    def _close_recorder(self) -> None:
        if self._recorder is not None:
            self._recorder.close()
            self._recorder = None
