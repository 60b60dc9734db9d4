"""The quasi-static pushing plant: integrator, contact events and the public class.

Integration
-----------
Each substep first moves the robot (:mod:`.kinematics`), then the box. For a fixed robot twist
the box's motion relative to the robot is autonomous, so it is integrated in the robot frame, per
contact mode (:mod:`.modes`), in a form that keeps the contact exactly: nothing moves relative to
the robot when sticking on a line contact (the box is exactly rigid with the bumper), pure
translation along the bumper when sliding on it, rotation about the contact point plus slip along
the reference face for a point contact, with the rates taken at the substep's midpoint (second
order). Events inside a substep are located and the substep is split there: a rotating rear face
turning flush with the bumper (it stops flush: line contact), a box corner reaching a bumper end,
a bumper end reaching a box corner (the contact continues on the other feature if the motion
keeps it there, else the box slides off and stays where it is). Residual drift is removed by the
separating-axis minimum translation (:mod:`.contact`), so the box never penetrates the bumper (to
rounding).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushmpc.geometry import pose_ahead
from pushmpc.interfaces import Measurement
from pushmpc.model.limit_surface import GRAVITY, LimitSurface
from pushmpc.model.params import ObjectParams, RobotParams
from pushmpc.plants.quasistatic.contact import (
    CLOSE_GAP,
    GAP_TOL,
    M_NPTS,
    M_NX,
    M_NY,
    M_ON_FACE1,
    M_ON_FACE2,
    M_Q1X,
    M_Q1Y,
    M_Q2X,
    M_Q2Y,
    M_REAR,
    M_SEP,
    SNAP_ANGLE,
    Continuation,
    Event,
    Manifold,
    continuation,
    manifold,
)
from pushmpc.plants.quasistatic.kinematics import HALF_PI, QUARTER_PI, arc, point_update, ramp, wrap
from pushmpc.plants.quasistatic.modes import (
    LINE_SLIDE_N,
    LINE_SLIDE_P,
    LINE_STICK,
    MODE_NAMES,
    POINT_SLIDE_N,
    POINT_SLIDE_P,
    POINT_STICK,
    R_L1N,
    R_L1T,
    R_L2N,
    R_L2T,
    R_MODE,
    R_POINT,
    R_SLIP,
    R_VX,
    R_VY,
    R_WZ,
    SEPARATED,
    SEPARATED_RESULT,
    ContactState,
    ModeResult,
    continues,
    solve,
)

__all__ = ["DEFAULT_MAX_SUBSTEP", "QuasiStaticPlant"]

DEFAULT_MAX_SUBSTEP = 0.01
"""Longest substep [s]: ``ceil(Ts / DEFAULT_MAX_SUBSTEP)`` substeps per control period (10 at the
paper's ``Ts = 0.1 s``); chosen by the convergence study in ``tests/test_quasistatic.py``."""

_Snapshot = tuple[float, float, float, float, float, float, float, float, int, float, Manifold]
"""What a contact solution was computed from, unpacked in :meth:`QuasiStaticPlant._contact_state`:
``(x0, y0, th0, t_in, v, w, px, py, kq, psi, manifold)``: the robot pose at the substep start,
the time into the substep, the robot twist, the box's relative pose and the manifold."""


def _pose(value: ArrayLike, what: str) -> NDArray[np.float64]:
    pose = np.asarray(value, dtype=float)
    if pose.shape != (3,) or not np.isfinite(pose).all():
        raise ValueError(f"{what} must be three finite numbers (x, y, θ), got {value!r}")
    return pose.copy()


def _number(value: object, what: str, *, positive: bool = True) -> float:
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a number, got {value!r}") from None
    if not math.isfinite(x) or (x <= 0.0 if positive else x < 0.0):
        raise ValueError(f"{what} must be finite and {'> 0' if positive else '>= 0'}, "
                         f"got {value!r}")
    return x


class QuasiStaticPlant:
    """Quasi-static pushing of a box by a unicycle robot with a flat bumper (implements
    :class:`pushmpc.interfaces.Plant`; physics in :mod:`pushmpc.plants.quasistatic`).

    Parameters
    ----------
    robot, obj:
        The robot (bumper, velocity and acceleration limits) and the pushed box (size, mass,
        friction, support pressure).
    Ts:
        Control period [s]: one :meth:`step` advances this long.
    robot_pose:
        Axle centre and heading ``(x, y, θ)`` that :meth:`reset` uses by default.
    object_pose:
        Box centre and heading that :meth:`reset` uses by default; None: touching the bumper,
        centred on it, with the robot's heading.
    max_substep:
        Longest integration substep [s]; :attr:`substeps` substeps make one control period.

    :meth:`reset` must be called before :meth:`step`. The plant is deterministic (no randomness,
    no threads) and holds no resources; it is a context manager for symmetry with other plants.
    """

    name = "quasistatic"

    def __init__(self, robot: RobotParams, obj: ObjectParams, Ts: float, *,
                 robot_pose: ArrayLike = (0.0, 0.0, 0.0), object_pose: ArrayLike | None = None,
                 max_substep: float = DEFAULT_MAX_SUBSTEP) -> None:
        self._Ts = _number(Ts, "Ts")
        self.max_substep = _number(max_substep, "max_substep")
        b = float(robot.bumper_offset)
        if not math.isfinite(b):
            raise ValueError(f"robot.bumper_offset must be finite, got {robot.bumper_offset!r}")
        for field in ("bumper_width", "max_speed", "max_turn_rate", "max_accel",
                      "max_ang_accel"):
            _number(getattr(robot, field), f"robot.{field}")
        if len(obj.size) != 2:
            raise ValueError(f"obj.size must be (length, width), got {obj.size!r}")
        length = _number(obj.size[0], "obj.size[0] (length)")
        width = _number(obj.size[1], "obj.size[1] (width)")
        _number(obj.mass, "obj.mass")
        _number(obj.mu_ground, "obj.mu_ground")
        _number(obj.mu_pusher, "obj.mu_pusher", positive=False)
        self.robot = robot
        self.obj = obj
        self._robot_pose0 = _pose(robot_pose, "robot_pose")
        self._object_pose0 = (
            pose_ahead(self._robot_pose0, robot.bumper_offset + 0.5 * obj.size[0])
            if object_pose is None else _pose(object_pose, "object_pose"))
        self._n = max(1, math.ceil(self._Ts / self.max_substep - 1e-9))
        self._dt = self._Ts / self._n
        self._b = b
        self._h = 0.5 * float(robot.bumper_width)
        self._vmax = float(robot.max_speed)
        self._wmax = float(robot.max_turn_rate)
        self._dv = float(robot.max_accel) * self._dt
        self._dw = float(robot.max_ang_accel) * self._dt
        self._acc = float(robot.max_accel)
        self._angacc = float(robot.max_ang_accel)
        self._half = (0.5 * length, 0.5 * width)
        ls = LimitSurface.for_support(length, width, obj.mass, obj.mu_ground, obj.pressure,
                                      GRAVITY, com_offset=obj.com_offset,
                                      pressure_grid=obj.pressure_grid)
        self.limit_surface = ls
        """The box's floor friction (:class:`~pushmpc.model.limit_surface.LimitSurface`)."""
        self._k = (ls.f_max / ls.m_max) ** 2
        self._mu = float(obj.mu_pusher)
        self._size_scale = 1.0 + abs(self._b) + length + width
        self._ready = False
        self._last: ModeResult | None = None
        self._last_ctx: _Snapshot | tuple[()] = ()

    # ---------------------------------------------------------------------------- setup
    @property
    def Ts(self) -> float:
        """Control period [s]."""
        return self._Ts

    @property
    def substeps(self) -> int:
        """Substeps per control period."""
        return self._n

    def reset(self, robot_pose: ArrayLike | None = None,
              object_pose: ArrayLike | None = None) -> Measurement:
        """Place the robot (at rest) and the box; returns the measurement at ``t = 0``.

        None takes the pose given at construction (for the box, the bumper-touching pose
        resolved then). A box placed overlapping the bumper is moved out along the minimum
        translation.
        """
        r = self._robot_pose0 if robot_pose is None else _pose(robot_pose, "robot_pose")
        o = self._object_pose0 if object_pose is None else _pose(object_pose, "object_pose")
        self._x, self._y, self._th = float(r[0]), float(r[1]), float(r[2])
        self._v = 0.0
        self._w = 0.0
        self._ox, self._oy, self._oth = float(o[0]), float(o[1]), float(o[2])
        self._set_rel_from_world()
        self._man = self._manifold()
        if self._man[M_SEP] < 0.0:
            self._project()
            self._world_from_rel()
        self._steps = 0
        self._last = None
        self._last_ctx = ()
        self._ready = True
        return self._measure()

    def displace_object(self, delta: ArrayLike) -> Measurement:
        """Shove the box by ``(dx, dy, dθ)`` (world frame) [m, m, rad]; a box shoved into the
        bumper is moved back out along the minimum translation. Returns the measurement."""
        if not self._ready:
            raise RuntimeError("call reset() before displace_object()")
        dx, dy, dth = _pose(delta, "delta")
        self._ox, self._oy, self._oth = self._ox + dx, self._oy + dy, self._oth + dth
        self._set_rel_from_world()
        self._man = self._manifold()
        if self._man[M_SEP] < 0.0:
            self._project()
        self._world_from_rel()
        return self._measure()

    def close(self) -> None:
        """Nothing to release (safe to call twice; the plant can be reset again afterwards)."""

    def __enter__(self) -> QuasiStaticPlant:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------------ frames
    def _set_rel_from_world(self) -> None:
        """Relative pose (robot frame) from the world poses of robot and box."""
        c = math.cos(self._th)
        s = math.sin(self._th)
        dx = self._ox - self._x
        dy = self._oy - self._y
        self._px = c * dx + s * dy
        self._py = c * dy - s * dx
        self._set_angle(self._oth - self._th)

    def _set_angle(self, phi: float) -> None:
        """Split the relative heading into quarter turns ``kq`` and ``psi`` in (-π/4, π/4]."""
        kq = round(phi / HALF_PI)
        psi = phi - kq * HALF_PI
        if psi > QUARTER_PI:
            psi -= HALF_PI
            kq += 1
        elif psi <= -QUARTER_PI:
            psi += HALF_PI
            kq -= 1
        self._kq = kq
        self._set_psi(psi)

    def _set_psi(self, psi: float) -> None:
        """Set the reduced angle (renormalising quarter turns) and the derived geometry."""
        if psi > QUARTER_PI:
            psi -= HALF_PI
            self._kq += 1
        elif psi <= -QUARTER_PI:
            psi += HALF_PI
            self._kq -= 1
        if -SNAP_ANGLE < psi < SNAP_ANGLE:
            psi = 0.0
        self._psi = psi
        if psi == 0.0:
            self._cp, self._sp = 1.0, 0.0
        else:
            self._cp, self._sp = math.cos(psi), math.sin(psi)
        if self._kq % 2 == 0:
            self._ha, self._hc = self._half
        else:
            self._hc, self._ha = self._half

    def _world_from_rel(self) -> None:
        """World pose of the box from the robot pose and the relative pose."""
        c = math.cos(self._th)
        s = math.sin(self._th)
        self._ox = self._x + c * self._px - s * self._py
        self._oy = self._y + s * self._px + c * self._py
        self._oth = self._th + self._kq * HALF_PI + self._psi

    def _manifold(self) -> Manifold:
        """Contact manifold of the current relative pose."""
        return manifold(self._px, self._py, self._cp, self._sp, self._ha, self._hc, self._b,
                        self._h)

    def _project(self) -> None:
        """Remove a penetration (or a drift gap) by the separating-axis minimum translation."""
        for _ in range(3):
            sep = self._man[M_SEP]
            if sep == 0.0 or not sep < CLOSE_GAP:
                return
            man = self._man
            if man[M_NPTS] == 0:  # a drift gap just above GAP_TOL: the manifold at zero gap
                man = manifold(self._px, self._py, self._cp, self._sp, self._ha, self._hc,
                               self._b, self._h, CLOSE_GAP)
                if man[M_NPTS] == 0:
                    return
            self._px -= sep * man[M_NX]
            self._py -= sep * man[M_NY]
            self._man = self._manifold()
            if -GAP_TOL < self._man[M_SEP] <= GAP_TOL:
                return

    # --------------------------------------------------------------------------- step
    def step(self, command: tuple[float, float]) -> Measurement:
        """Apply the velocity command ``(v, ω)`` [m/s, rad/s] for one control period ``Ts``."""
        if not self._ready:
            raise RuntimeError("call reset() before step()")
        try:
            v, omega = command
            vc = float(v)
            wc = float(omega)
        except (TypeError, ValueError):
            raise ValueError(f"command must be a pair of numbers (v, ω), got {command!r}") from None
        if not (math.isfinite(vc) and math.isfinite(wc)):
            raise ValueError(f"command must be finite (got {v}, {omega})")
        vmax = self._vmax
        wmax = self._wmax
        vc = min(max(vc, -vmax), vmax)
        wc = min(max(wc, -wmax), wmax)
        dt = self._dt
        mu = self._mu
        k = self._k
        size = self._size_scale
        for _ in range(self._n):
            # Actual velocity: rate-limited toward the command, mean over the substep.
            vm, self._v = ramp(self._v, vc, self._dv, self._acc, dt)
            wm, self._w = ramp(self._w, wc, self._dw, self._angacc, dt)
            x0, y0, th0 = self._x, self._y, self._th
            # Robot: exact unicycle arc with the mean (v, ω).
            self._x, self._y, self._th = arc(x0, y0, th0, vm, wm, dt)
            # Box: the relative motion is autonomous for a given robot twist; a substep is split
            # where the contact point reaches the end of the bumper or of a box face.
            man = self._man
            if man[M_NPTS] == 0:
                self._last = SEPARATED_RESULT
                self._last_ctx = (x0, y0, th0, 0.0, vm, wm, self._px, self._py, self._kq,
                                  self._psi, man)
                self._after_detach(0.0, x0, y0, th0, vm, wm)
                continue
            tol = 1e-12 * (abs(vm) + abs(wm) * size) * size
            used = 0.0
            detach = -1.0
            cont: Continuation | None = None
            for seg in range(3):
                if cont is not None:
                    # Just past a corner event: continue on the other feature type if the
                    # motion keeps the contact on it, else the box slides off (or, for a
                    # corner leaving the bumper end, fall back to the separating-axis manifold).
                    res = solve(vm, wm, self._px, self._py, cont.manifold, mu, k, tol)
                    if res[R_MODE] == SEPARATED or continues(res, cont):
                        man = cont.manifold
                    elif not cont.manifold[M_ON_FACE1]:
                        res = SEPARATED_RESULT
                    elif man[M_NPTS] == 0:
                        detach = used
                        break
                    else:
                        res = solve(vm, wm, self._px, self._py, man, mu, k, tol)
                    cont = None
                else:
                    res = solve(vm, wm, self._px, self._py, man, mu, k, tol)
                self._last = res
                self._last_ctx = (x0, y0, th0, used, vm, wm, self._px, self._py, self._kq,
                                  self._psi, man)
                mode = res[R_MODE]
                if mode == SEPARATED:
                    detach = used
                    break
                if mode == LINE_STICK:  # rigid with the bumper: relative pose unchanged
                    break
                span, event = self._advance_relative(res, man, vm, wm, dt - used, tol, seg < 2)
                used += span
                man = self._manifold()
                self._man = man
                sep = man[M_SEP]
                if sep < 0.0 or (sep < CLOSE_GAP and man[M_NPTS] == 0):
                    self._project()
                    man = self._man
                if used >= dt * (1.0 - 1e-12):
                    break
                if event is not None:
                    cont = continuation(event, self._px, self._py, self._cp, self._sp)
                    continue
                if man[M_NPTS] == 0:
                    detach = used
                    break
            if detach >= 0.0:
                self._after_detach(detach, x0, y0, th0, vm, wm)
            else:
                self._world_from_rel()
        self._steps += 1
        if self._th > math.pi or self._th <= -math.pi:
            self._th = wrap(self._th)
            if self._man[M_NPTS] == 0:
                self._set_rel_from_world()  # separated: the box stays where it is
            else:
                self._world_from_rel()
        return self._measure()

    def _after_detach(self, t_free: float, x0: float, y0: float, th0: float, v: float,
                      w: float) -> None:
        """The box is free from ``t_free`` into the substep on: it stays where it was then."""
        if t_free > 0.0:  # world pose of the box when contact was lost
            xr, yr, thr = arc(x0, y0, th0, v, w, t_free)
            c = math.cos(thr)
            s = math.sin(thr)
            self._ox = xr + c * self._px - s * self._py
            self._oy = yr + s * self._px + c * self._py
            self._oth = thr + self._kq * HALF_PI + self._psi
        self._set_rel_from_world()
        self._man = self._manifold()
        if self._man[M_SEP] < 0.0:  # the bumper reached the box: push it out of the bumper
            self._project()
            self._world_from_rel()

    def _advance_relative(self, res: ModeResult, man: Manifold, v: float, w: float, dt: float,
                          tol: float, events: bool) -> tuple[float, Event | None]:
        """Advance the box relative to the robot over ``dt`` in a sliding or pivoting mode.

        The configuration in contact is parametrised by the contact point's position along the
        reference face and the box angle; their rates (slip speed, relative turn rate) are taken
        at the midpoint of the substep (explicit midpoint rule, second order) and applied as a
        rotation about the contact point plus a slip along the face, which keeps the contact
        point exactly on the reference face. If the midpoint lies in another contact
        configuration (a point reaches a bumper or face end, the face turns flush) the rates at
        the start are used. With ``events``, a point contact whose contact point would pass the
        end of its reference face (bumper end, box corner) stops there. Returns the time advanced
        and the event (None, or where a box corner reached a bumper end or a bumper end reached
        a box corner).
        """
        px0, py0, kq0, psi0 = self._px, self._py, self._kq, self._psi
        mode = res[R_MODE]
        if mode == LINE_SLIDE_P or mode == LINE_SLIDE_N:
            self._py = py0 + 0.5 * dt * res[R_SLIP]
            man_h = self._manifold()
            rate = res[R_SLIP]
            if man_h[M_NPTS] == 2:
                res_h = solve(v, w, px0, self._py, man_h, self._mu, self._k, tol)
                if res_h[R_MODE] == LINE_SLIDE_P or res_h[R_MODE] == LINE_SLIDE_N:
                    rate = res_h[R_SLIP]
            self._py = py0 + dt * rate
            return dt, None
        if res[R_POINT] == 0:
            qx, qy, on_face = man[M_Q1X], man[M_Q1Y], man[M_ON_FACE1]
        else:
            qx, qy, on_face = man[M_Q2X], man[M_Q2Y], man[M_ON_FACE2]
        nx, ny = man[M_NX], man[M_NY]
        turn = res[R_WZ] - w
        slip = res[R_SLIP]
        px, py, psi = point_update(px0, py0, psi0, qx, qy, nx, ny, on_face, 0.5 * dt * turn,
                                   0.5 * dt * slip, False)
        self._px, self._py = px, py
        self._set_psi(psi)
        man_h = self._manifold()
        if man_h[M_NPTS] == 1 and man_h[M_ON_FACE1] == on_face:
            reach = 0.5 * dt * (abs(v) + abs(w) * self._size_scale) + 1e-9
            if abs(man_h[M_Q1X] - qx) + abs(man_h[M_Q1Y] - qy) <= 2.0 * reach:
                res_h = solve(v, w, px, py, man_h, self._mu, self._k, tol)
                if res_h[R_MODE] >= POINT_STICK:
                    turn = res_h[R_WZ] - w
                    slip = res_h[R_SLIP]
        self._kq = kq0
        self._set_psi(psi0)
        span = dt
        event = None
        if events and slip != 0.0:
            if not on_face:  # a box corner sliding along the bumper face (tangent +y)
                end = self._h if slip > 0.0 else -self._h
                if abs(qy) <= self._h:
                    tau = (end - qy) / slip
                    if 0.0 < tau < dt:
                        span = tau
                        event = Event(False, qx, end)
            else:  # a bumper end sliding along a box face: its face coordinate decreases
                tx, ty = -ny, nx
                sig = tx * (qx - px0) + ty * (qy - py0)
                half = self._hc if abs(nx * self._cp + ny * self._sp) > 0.5 else self._ha
                end = -half if slip > 0.0 else half
                if abs(sig) <= half:
                    tau = (sig - end) / slip
                    if 0.0 < tau < dt:
                        span = tau
                        event = Event(True, qx, qy)
        if events and man[M_REAR] and psi0 != 0.0 and turn != 0.0:
            tau = -psi0 / turn  # the rear face turns flush with the bumper
            if 0.0 < tau < span:
                span = tau
                event = None
        px, py, psi = point_update(px0, py0, psi0, qx, qy, nx, ny, on_face, span * turn,
                                   span * slip, man[M_REAR])
        if span < dt and event is None:
            psi = 0.0 if abs(psi) < 1e-9 else psi
        self._px, self._py = px, py
        self._set_psi(psi)
        return span, event

    # --------------------------------------------------------------------- diagnostics
    def _measure(self) -> Measurement:
        return Measurement(
            t=self._steps * self._Ts,
            robot_pose=np.array([self._x, self._y, wrap(self._th)]),
            robot_velocity=np.array([self._v, self._w]),
            object_pose=np.array([self._ox, self._oy, wrap(self._oth)]),
        )

    @property
    def contact(self) -> ContactState | None:
        """The contact solution in the last substep (None before the first step)."""
        if self._last is None or not self._last_ctx:
            return None
        return self._contact_state(self._last, self._last_ctx)

    def instantaneous(self, v: float, omega: float) -> ContactState:
        """Contact solution if the robot moved with ``(v, ω)`` now (nothing is advanced)."""
        if not self._ready:
            raise RuntimeError("call reset() before instantaneous()")
        man = self._man
        v = float(v)
        omega = float(omega)
        if man[M_NPTS] == 0:
            res: ModeResult = SEPARATED_RESULT
        else:
            size = self._size_scale
            tol = 1e-12 * (abs(v) + abs(omega) * size) * size
            res = solve(v, omega, self._px, self._py, man, self._mu, self._k, tol)
        ctx = (self._x, self._y, self._th, 0.0, v, omega, self._px, self._py, self._kq,
               self._psi, man)
        return self._contact_state(res, ctx)

    def _contact_state(self, res: ModeResult, ctx: _Snapshot) -> ContactState:
        x, y, th, t_in, v, w, px, py, kq, psi, man = ctx
        if t_in > 0.0:
            x, y, th = arc(x, y, th, v, w, t_in)
        c, s = math.cos(th), math.sin(th)
        rot = np.array([[c, -s], [s, c]])
        mode = res[R_MODE]
        nx, ny = man[M_NX], man[M_NY]
        npts = man[M_NPTS]
        if mode == SEPARATED or npts == 0:
            pts_r = np.zeros((0, 2))
            f_r = np.zeros((0, 2))
            nrm = np.zeros((0, 2))
        else:
            pts = [(man[M_Q1X], man[M_Q1Y])]
            fn = [(res[R_L1N], res[R_L1T])]
            if npts == 2:
                pts.append((man[M_Q2X], man[M_Q2Y]))
                fn.append((res[R_L2N], res[R_L2T]))
            if mode in (POINT_STICK, POINT_SLIDE_P, POINT_SLIDE_N):
                pts = [pts[res[R_POINT]]]
                fn = [(res[R_L1N], res[R_L1T])]
            pts_r = np.array(pts)
            # (l_n, l_t) -> robot-axes force with t = (-ny, nx).
            f_r = np.array([[ln * nx - lt * ny, ln * ny + lt * nx] for ln, lt in fn])
            nrm = np.tile([nx, ny], (len(pts), 1))
        cand = [(man[M_Q1X], man[M_Q1Y]), (man[M_Q2X], man[M_Q2Y])][:npts]
        cand_r = np.array(cand) if cand else np.zeros((0, 2))
        r_c = np.array([px, py])
        F = f_r.sum(axis=0) if len(f_r) else np.zeros(2)
        tau = float(sum((p[0] - px) * f[1] - (p[1] - py) * f[0] for p, f in zip(pts_r, f_r,
                                                                                strict=True)))
        w_raw = np.array([F[0], F[1], tau])
        norm = math.sqrt(F[0] ** 2 + F[1] ** 2 + self._k * tau * tau)
        scale = self.limit_surface.f_max / norm if norm > 0.0 else 0.0
        V_r = np.array([res[R_VX], res[R_VY], res[R_WZ]])
        origin = np.array([x, y])
        return ContactState(
            mode=MODE_NAMES[mode],
            robot_pose=np.array([x, y, wrap(th)]),
            robot_twist=np.array([v, w]),
            object_pose=np.concatenate([origin + rot @ r_c, [wrap(th + kq * HALF_PI + psi)]]),
            candidates=origin + cand_r @ rot.T if len(cand_r) else cand_r,
            points=origin + pts_r @ rot.T if len(pts_r) else pts_r,
            normals=nrm @ rot.T if len(nrm) else nrm,
            forces=scale * (f_r @ rot.T) if len(f_r) else f_r,
            wrench=scale * np.concatenate([rot @ w_raw[:2], [w_raw[2]]]),
            object_twist=np.concatenate([rot @ V_r[:2], [V_r[2]]]),
            slip=float(res[R_SLIP]),
        )
