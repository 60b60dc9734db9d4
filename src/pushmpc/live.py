"""Live view of a run in Foxglove (``pushmpc run SCENARIO --live``; optional extra ``[live]``).

:class:`LiveView` serves a Foxglove WebSocket (the ``foxglove-sdk`` package) on 127.0.0.1 and,
as :func:`pushmpc.simulate`'s per-step callback, publishes every control step::

    /tf                FrameTransforms  world -> robot, world -> package (true poses)
    /scene             SceneUpdate      the shapes of pushmpc.scene: robot and package footprints,
                                        the plan's robot path, the executed trails every step;
                                        the room, the obstacles, the goal and the planned
                                        package path at the first step and then once a second
    /pushmpc/errors    JSON             e = (e_x, e_y, e_theta, e_v, e_omega) [m, rad, m/s, rad/s]
    /pushmpc/inputs    JSON             the command (v, omega) [m/s, rad/s], u = (a, eps)
    /pushmpc/contact   JSON             f_c = (f1R, f1L, f2R, f2L) [N], the contact test, and the
                                        friction-cone use per contact point (key left out
                                        while that point carries no normal force)
    /pushmpc/phase     JSON             the task phase, the step's status, t [s]

Messages are built from the step's measurement and :class:`~pushmpc.interfaces.ControlStep`
(the values the log row gets), no file is touched, and a JSON field whose value is not finite
is left out. Stamps (and log times) are the wall clock at the first step plus the simulated
``t``. The run is paced to ``rate`` × real time: step ``k`` is published no earlier than
``t_k / rate`` after the first (a slower simulation is not held back further).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from pushmpc.scene import FLAT, Shape, Trail, body_shapes, static_shapes, step_shapes

if TYPE_CHECKING:
    from pushmpc.interfaces import ControlStep, Measurement
    from pushmpc.scenario import Scenario

__all__ = ["DEFAULT_PORT", "EXTRA_HINT", "FRAMES", "TOPICS", "LiveUnavailable", "LiveView",
           "require_foxglove"]

DEFAULT_PORT = 8765
"""Port of the WebSocket (Foxglove's default connection string)."""

EXTRA_HINT = "pip install 'pushmpc[live]'"
"""How to install what :class:`LiveView` needs."""

FRAMES: dict[str, str] = {"world": "world", "robot": "robot", "package": "package"}
"""Frame ids of the live view (keys: :mod:`pushmpc.scene`'s symbolic frames)."""

TOPICS: dict[str, str] = {
    "tf": "/tf", "scene": "/scene", "errors": "/pushmpc/errors", "inputs": "/pushmpc/inputs",
    "contact": "/pushmpc/contact", "phase": "/pushmpc/phase",
}
"""Topic of each stream."""

_STATIC_PERIOD = 1.0  # s of wall time between two publications of the static shapes


class LiveUnavailable(RuntimeError):
    """The Foxglove SDK is not installed (the message says how to install it)."""


def require_foxglove() -> Any:
    """The ``foxglove`` module, or :class:`LiveUnavailable` naming the extra."""
    try:
        import foxglove
        import foxglove.channels
        import foxglove.messages
    except ImportError:
        raise LiveUnavailable(f"--live needs the Foxglove SDK (extra [live]): {EXTRA_HINT}"
                              ) from None
    return foxglove


def _number_schema(*names: str, strings: tuple[str, ...] = (),
                   flags: tuple[str, ...] = ()) -> dict[str, Any]:
    props: dict[str, Any] = {n: {"type": "number"} for n in names}
    props.update({n: {"type": "string"} for n in strings})
    props.update({n: {"type": "boolean"} for n in flags})
    return {"type": "object", "properties": props}


def _finite(values: dict[str, Any]) -> dict[str, Any]:
    """``values`` without the numbers that are not finite (JSON has no NaN)."""
    return {k: v for k, v in values.items()
            if not isinstance(v, float) or math.isfinite(v)}


class LiveView:
    """A Foxglove WebSocket server that shows a run as it happens (module docstring).

    Parameters
    ----------
    sc
        The scenario that runs (room, sizes, goal or reference path).
    port
        TCP port on 127.0.0.1; 0 picks a free one (:attr:`port` tells which).
    rate
        Pace of the run: ``rate`` × real time (> 0).
    then
        Called after each step's publication with the same arguments (e.g. a progress bar),
        and closed (if it has ``close``) by :meth:`close`.
    host
        Address to bind (loopback by default).
    clock, sleep
        The wall clock [s] and the wait used for pacing (for tests).
    """

    def __init__(self, sc: Scenario, *, port: int = DEFAULT_PORT, rate: float = 1.0,
                 then: Callable[[Measurement, ControlStep], None] | None = None,
                 host: str = "127.0.0.1", clock: Callable[[], float] = time.perf_counter,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        if not (math.isfinite(rate) and rate > 0.0):
            raise ValueError(f"rate: must be a finite number > 0, got {rate!r}")
        fg = require_foxglove()
        from foxglove.channels import FrameTransformsChannel, SceneUpdateChannel

        self.sc, self.rate, self.host = sc, float(rate), host
        self.policy: Any = None
        """The policy whose plan :func:`~pushmpc.scene.static_shapes` draws (set it before the
        run; None draws no planned path for a goal task)."""
        self.then, self._clock, self._sleep = then, clock, sleep
        self._m = fg.messages
        self._ctx = fg.Context()
        self._server = fg.start_server(host=host, port=int(port), context=self._ctx,
                                       name="pushmpc")
        self.port: int = int(self._server.port)
        self._tf = FrameTransformsChannel(TOPICS["tf"], context=self._ctx)
        self._scene = SceneUpdateChannel(TOPICS["scene"], context=self._ctx)
        json_channel = fg.Channel
        self._json = {
            "errors": json_channel(TOPICS["errors"], context=self._ctx, schema=_number_schema(
                "t", "e_x", "e_y", "e_theta", "e_v", "e_omega")),
            "inputs": json_channel(TOPICS["inputs"], context=self._ctx, schema=_number_schema(
                "t", "v", "omega", "a", "eps")),
            "contact": json_channel(TOPICS["contact"], context=self._ctx, schema=_number_schema(
                "t", "f1R", "f1L", "f2R", "f2L", "cone_use1", "cone_use2",
                flags=("contact",))),
            "phase": json_channel(TOPICS["phase"], context=self._ctx, schema=_number_schema(
                "t", strings=("phase", "status"))),
        }
        self._bodies = body_shapes(sc)
        self._robot_trail, self._package_trail = Trail(), Trail()
        self._start_ns: int | None = None
        self._wall0 = 0.0
        self._last_static = -math.inf
        self.steps = 0
        """Steps published so far."""
        self.publish_times: list[float] = []
        """Wall time [s] each step's publication took (pacing not included)."""
        self._closed = False

    # ------------------------------------------------------------------ public
    @property
    def url(self) -> str:
        """``ws://HOST:PORT``, the address to open in Foxglove."""
        return f"ws://{self.host}:{self.port}"

    def __call__(self, meas: Measurement, step: ControlStep) -> None:
        """Publish one step (a :func:`pushmpc.simulate` progress callback), paced."""
        t = float(meas.t)
        now = self._clock()
        if self._start_ns is None:
            self._start_ns = time.time_ns()
            self._wall0 = now - t / self.rate
        else:
            wait = self._wall0 + t / self.rate - now
            if wait > 0.0:
                self._sleep(wait)
        t_pub = self._clock()
        self.publish(meas, step, static=t_pub - self._last_static >= _STATIC_PERIOD)
        self.publish_times.append(self._clock() - t_pub)
        if self.then is not None:
            self.then(meas, step)

    def publish(self, meas: Measurement, step: ControlStep, *, static: bool = False) -> None:
        """Publish the messages of one step (``static``: the static shapes too)."""
        from pushmpc.io_mcap import friction_cone_use, predicted_poses

        if self._start_ns is None:
            self._start_ns = time.time_ns()
        t = float(meas.t)
        ns = self._start_ns + round(t * 1e9)
        stamp = self._m.Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)
        robot = [float(v) for v in np.asarray(meas.robot_pose, dtype=float)]
        package = [float(v) for v in np.asarray(meas.object_pose, dtype=float)]
        self._tf.log(self._m.FrameTransforms(transforms=[
            self._transform(stamp, "robot", robot), self._transform(stamp, "package", package)]),
            log_time=ns)
        self._robot_trail.append(robot[0], robot[1])
        self._package_trail.append(package[0], package[1])
        plan = None
        if step.plan is not None:
            sc = self.sc
            plan = predicted_poses(robot, step.command, step.plan.inputs, sc.controller.Ts,
                                   sc.robot.max_speed, sc.robot.max_turn_rate)
        shapes = self._bodies + step_shapes(plan, self._robot_trail, self._package_trail)
        if static:
            shapes = static_shapes(self.sc, self.policy) + shapes
            self._last_static = self._clock()
        self._scene.log(self._m.SceneUpdate(entities=[self._entity(s, stamp) for s in shapes]),
                        log_time=ns)
        e = [float(v) for v in step.error]
        self._json["errors"].log(_finite({"t": t, **dict(zip(
            ("e_x", "e_y", "e_theta", "e_v", "e_omega"), e, strict=True))}), log_time=ns)
        cmd = [float(v) for v in step.command]
        u = [float(v) for v in step.inputs]
        self._json["inputs"].log(_finite({"t": t, "v": cmd[0], "omega": cmd[1], "a": u[0],
                                          "eps": u[1]}), log_time=ns)
        f = [float(v) for v in step.forces]
        use = friction_cone_use(f)
        contact: dict[str, Any] = {"t": t, **dict(zip(("f1R", "f1L", "f2R", "f2L"), f,
                                                      strict=True)),
                                   "cone_use1": float(use[0]), "cone_use2": float(use[1])}
        if step.contact is not None:
            contact["contact"] = bool(step.contact)
        self._json["contact"].log(_finite(contact), log_time=ns)
        self._json["phase"].log({"t": t, "phase": str(step.phase or "push1"),
                                 "status": str(step.status.value)}, log_time=ns)
        self.steps += 1

    def close(self) -> None:
        """Stop the server (and close ``then``); idempotent."""
        if self._closed:
            return
        self._closed = True
        try:
            self._server.stop()
        finally:
            if self.then is not None and hasattr(self.then, "close"):
                self.then.close()

    def __enter__(self) -> LiveView:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ messages
    def _pose(self, x: float, y: float, yaw: float, z: float = 0.0) -> Any:
        m = self._m
        return m.Pose(position=m.Vector3(x=x, y=y, z=z),
                      orientation=m.Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * yaw),
                                               w=math.cos(0.5 * yaw)))

    def _transform(self, stamp: Any, child: str, pose: list[float]) -> Any:
        m = self._m
        return m.FrameTransform(
            timestamp=stamp, parent_frame_id=FRAMES["world"], child_frame_id=FRAMES[child],
            translation=m.Vector3(x=pose[0], y=pose[1], z=0.0),
            rotation=m.Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * pose[2]),
                                  w=math.cos(0.5 * pose[2])))

    def _entity(self, s: Shape, stamp: Any) -> Any:
        m = self._m
        color = m.Color(r=s.color[0], g=s.color[1], b=s.color[2], a=s.color[3])
        kw: dict[str, Any] = {}
        if s.kind == "box":
            kw["cubes"] = [m.CubePrimitive(
                pose=self._pose(*s.pose, z=0.5 * s.size[2]),
                size=m.Vector3(x=s.size[0], y=s.size[1], z=s.size[2]), color=color)]
        else:
            pts = np.zeros((0, 2)) if s.points is None else s.points
            kw["lines"] = [m.LinePrimitive(
                type=m.LinePrimitiveLineType.LineLoop if s.closed
                else m.LinePrimitiveLineType.LineStrip,
                pose=self._pose(0.0, 0.0, 0.0, z=FLAT), thickness=0.02, scale_invariant=False,
                points=[m.Point3(x=float(x), y=float(y), z=0.0) for x, y in pts.tolist()],
                color=color)]
        return m.SceneEntity(timestamp=stamp, frame_id=FRAMES[s.frame], id=s.id,
                             frame_locked=s.frame != "world", **kw)
