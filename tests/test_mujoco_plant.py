"""MuJoCo plant: friction identification, pushing, command tracking, determinism, rendering.

Every test checks numbers against an independent reference: the closed-form limit surface of
:class:`pushmpc.model.limit_surface.LimitSurface`, the corner-support torque ``μ m g √(L²+W²)/2``,
rigid-attachment kinematics and the commanded velocities. The floor friction's agreement with the
exact Coulomb law of each pressure distribution is checked in ``tests/test_support_model.py``.
"""

from __future__ import annotations

import math
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np
import pytest

from pushmpc.geometry import relative_pose
from pushmpc.interfaces import Plant
from pushmpc.model.limit_surface import GRAVITY, LimitSurface, rectangle_polar_moment
from pushmpc.model.params import ObjectParams, RobotParams
from pushmpc.plants import create_plant
from pushmpc.plants.mujoco_plant import MujocoPlant, assets_dir, build_model, support_cells
from pushmpc.plants.settings import MujocoSettings

TS = 0.1  # control period [s]
FAR = (-5.0, 0.0, 0.0)  # robot pose far away from a package at the origin


def _touching(robot: RobotParams, obj: ObjectParams,
              robot_pose: tuple[float, float, float]) -> np.ndarray:
    """Package pose centred on the bumper, its rear face touching it."""
    x, y, th = robot_pose
    d = robot.bumper_offset + 0.5 * obj.size[0]
    return np.array([x + d * math.cos(th), y + d * math.sin(th), th])


def _lone_package(obj: ObjectParams) -> MujocoPlant:
    """A plant whose robot stays far away from the package (at the origin), reset."""
    p = MujocoPlant(RobotParams(), obj, TS, robot_pose=FAR, object_pose=(0.0, 0.0, 0.0))
    p.reset()
    return p


def _breakaway(obj: ObjectParams, kind: str, ref: float, angle: float = 0.0) -> float:
    """Smallest slowly ramped load (pure force through the centre at ``angle``, or pure torque)
    at which the package breaks away, as a fraction of ``ref``.

    The load rises to 0.85 ref in 0.5 s, then by 4 % of ref per second; breakaway is the first
    instant the centre moves at 1 mm/s (force) or the footprint's corner at 1 mm/s (torque). The
    detection lag is below 0.5 % of ref.
    """
    plant = _lone_package(obj)
    m, d, g = plant.model, plant.data, plant.geometry
    b, qv = g.package_body, g.package_qvel
    corner = 0.5 * math.hypot(*obj.size)
    dt = m.opt.timestep
    for i in range(int(6.0 / dt)):
        t = (i + 1) * dt
        load = ref * (0.85 * min(t / 0.5, 1.0) + 0.04 * max(t - 0.5, 0.0))
        if kind == "force":
            d.xfrc_applied[b, :3] = (load * math.cos(angle), load * math.sin(angle), 0.0)
        else:
            d.xfrc_applied[b, 5] = load
        mujoco.mj_step(m, d)
        speed = (math.hypot(d.qvel[qv], d.qvel[qv + 1]) if kind == "force"
                 else abs(d.qvel[qv + 2]) * corner)
        if speed > 1e-3:
            return load / ref
    raise AssertionError(f"no breakaway up to {load / ref:.3f} of the reference {kind}")


def test_create_plant_and_protocol() -> None:
    p = create_plant("mujoco", RobotParams(), ObjectParams(), TS, robot_pose=(1.0, 2.0, 0.0),
                     wheel_ki=0.0)
    assert isinstance(p, MujocoPlant)
    assert isinstance(p, Plant)
    assert p.name == "mujoco"
    assert p.substeps == 50  # 0.1 s / 2 ms
    # object_pose=None: touching the bumper, centred: 0.25 + 0.3/2 = 0.4 m ahead of the axle.
    m0 = p.reset()
    np.testing.assert_allclose(m0.robot_pose, (1.0, 2.0, 0.0), atol=2e-4)
    np.testing.assert_allclose(m0.object_pose, (1.4, 2.0, 0.0), atol=2e-4)
    p.close()


def _couple(points: np.ndarray, weights: np.ndarray, radii: np.ndarray) -> float:
    """``Σ w √(|c_i|² + ρ_i²)`` about the origin (the couple centre of a symmetric box)."""
    return float(weights @ np.sqrt((points**2).sum(axis=1) + radii**2))


@pytest.mark.parametrize("size", [(0.3, 0.3), (0.45, 0.25)])
def test_support_cells_uniform_pressure(size: tuple[float, float]) -> None:
    """12 cells of equal weight, centred on average, with the exact pure-couple torque."""
    cells = support_cells(ObjectParams(size=size))
    assert len(cells.weights) == 12
    assert cells.weights.sum() == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(cells.weights, 1 / 12, rtol=0.05)  # equal within a sample row
    np.testing.assert_allclose(cells.weights @ cells.points, 0.0, atol=1e-12)
    # the box's own torque limit, closed form: (1/A) ∬|r| dA (240 × 240 samples: 1e-5)
    rho = rectangle_polar_moment(*size) / (size[0] * size[1])
    assert _couple(cells.points, cells.weights, cells.spin_radii) == pytest.approx(rho, rel=2e-5)
    # torsion radii: alpha (0.70-0.76 here) times each cell's RMS radius h/√6 for a square cell
    assert 0.6 < cells.alpha < 0.85
    assert (cells.spin_radii > 0).all()
    # the points are spread over the whole footprint (not lumped at a radius)
    assert np.abs(cells.points[:, 0]).max() > 0.3 * size[0]
    assert np.abs(cells.points[:, 1]).max() > 0.25 * size[1]


def test_support_cells_off_centre_and_grid() -> None:
    """The cells' centre of pressure is the claimed one; corner loads are bilinear."""
    cells = support_cells(ObjectParams(com_offset=(0.03, -0.02)))
    np.testing.assert_allclose(cells.weights @ cells.points, (0.03, -0.02), atol=1e-9)
    # heavier contents on +x: the cells are narrower there, so more of them lie at x > 0
    assert (cells.points[:, 0] > 0).sum() > (cells.points[:, 0] < 0).sum()
    # a grid whose -x half is empty: every support point lies on the +x half
    half = support_cells(ObjectParams(pressure_grid=((0.0, 0.0), (1.0, 1.0))))
    assert (half.points[:, 0] > 0).all()
    np.testing.assert_allclose(half.weights @ half.points, (0.075, 0.0), atol=1e-9)
    corners = support_cells(ObjectParams(pressure="corners", com_offset=(0.05, 0.0)))
    np.testing.assert_allclose(np.abs(corners.points), 0.15)
    # ¼ (1 ± 2 dx/L): 1/3 on the +x corners, 1/6 on the -x ones
    np.testing.assert_allclose(np.sort(corners.weights), (1 / 6, 1 / 6, 1 / 3, 1 / 3))
    assert (corners.spin_radii == 0).all()


@pytest.mark.parametrize(("size", "mass", "mu"), [((0.3, 0.3), 2.0, 0.5), ((0.45, 0.25), 5.0, 0.3)])
def test_identification_uniform_pressure(size: tuple[float, float], mass: float,
                                         mu: float) -> None:
    """Measured breakaway force (three directions) and torque within 5 % of the closed form."""
    obj = ObjectParams(size=size, mass=mass, mu_ground=mu)
    ls = LimitSurface.rectangle(*size, mass, mu)
    for angle in (0.0, math.pi / 7, math.pi / 4):
        f = _breakaway(obj, "force", ls.f_max, angle)
        assert abs(f - 1.0) < 0.05, f"force at {angle:.2f} rad: {f:.4f} f_max"
    t = _breakaway(obj, "torque", ls.m_max)
    assert abs(t - 1.0) < 0.05, f"torque: {t:.4f} m_max"


def test_identification_corner_support() -> None:
    """pressure = "corners": torque μ m g √(L² + W²)/2 and force μ m g, within 5 %."""
    size, mass, mu = (0.4, 0.3), 3.0, 0.4
    obj = ObjectParams(size=size, mass=mass, mu_ground=mu, pressure="corners")
    f_max = mu * mass * GRAVITY
    m_corner = f_max * 0.5 * math.hypot(*size)
    assert abs(_breakaway(obj, "force", f_max) - 1.0) < 0.05
    assert abs(_breakaway(obj, "torque", m_corner) - 1.0) < 0.05
    # Sanity: the corner value really differs from the uniform one (by 1.7× for this box).
    assert m_corner / LimitSurface.rectangle(*size, mass, mu).m_max > 1.6


def test_no_creep_below_friction_limit() -> None:
    """A push of 0.95 f_max held for 3 s moves the package by less than 0.1 mm."""
    plant = _lone_package(ObjectParams())
    m, d, g = plant.model, plant.data, plant.geometry
    f = 0.95 * LimitSurface.rectangle(0.3, 0.3, 2.0, 0.5).f_max
    x0 = d.qpos[g.package_qpos]
    for i in range(1500):
        d.xfrc_applied[g.package_body, 0] = f * min(1.0, i / 100)
        mujoco.mj_step(m, d)
    assert abs(d.qpos[g.package_qpos] - x0) < 1e-4


def test_coasting_package_stops_like_coulomb() -> None:
    """Kinetic friction is dry friction: from 0.2 m/s the package stops after v²/(2 μ g)."""
    obj = ObjectParams()
    plant = _lone_package(obj)
    m, d, g = plant.model, plant.data, plant.geometry
    d.qvel[g.package_qvel] = 0.2
    x0 = d.qpos[g.package_qpos]
    mujoco.mj_step(m, d, nstep=200)
    expected = 0.2**2 / (2 * obj.mu_ground * GRAVITY)
    assert abs(d.qvel[g.package_qvel]) < 1e-6
    assert abs((d.qpos[g.package_qpos] - x0) - expected) < 0.05 * expected


def test_straight_push_keeps_package_centred() -> None:
    """v = 0.2 m/s over 2 m at a 0.5 rad heading: lateral drift < 5 mm, yaw < 1°, v within 2 %.

    The package starts at the default pose: touching the bumper, centred."""
    th0 = 0.5
    plant = MujocoPlant(RobotParams(), ObjectParams(), TS, robot_pose=(1.0, -2.0, th0))
    m0 = plant.reset()
    c, s = math.cos(th0), math.sin(th0)
    # 0.25 m bumper offset + 0.15 m half length ahead of the axle.
    np.testing.assert_allclose(m0.object_pose, (1.0 + 0.4 * c, -2.0 + 0.4 * s, th0), atol=2e-4)

    def lateral(meas) -> float:  # object offset from the robot's line, initial heading frame
        dx, dy = meas.object_pose[:2] - meas.robot_pose[:2]
        return -s * dx + c * dy

    lat0, yaw0 = lateral(m0), m0.object_pose[2]
    travelled, worst_lat, worst_yaw, speeds = 0.0, 0.0, 0.0, []
    while travelled < 2.0:
        meas = plant.step((0.2, 0.0))
        travelled = float(np.dot(meas.object_pose[:2] - m0.object_pose[:2], [c, s]))
        worst_lat = max(worst_lat, abs(lateral(meas) - lat0))
        worst_yaw = max(worst_yaw, abs(meas.object_pose[2] - yaw0))
        speeds.append(meas.robot_velocity[0])
    assert worst_lat < 5e-3, f"lateral drift {worst_lat * 1e3:.2f} mm"
    assert math.degrees(worst_yaw) < 1.0, f"yaw {math.degrees(worst_yaw):.3f} deg"
    steady = np.mean(speeds[-20:])
    assert abs(steady - 0.2) < 0.02 * 0.2, f"pushing speed {steady:.4f} m/s"
    # The package is still pressed against the bumper by about μ_g m g.
    f_max = LimitSurface.rectangle(0.3, 0.3, 2.0, 0.5).f_max
    assert 0.8 * f_max < plant.contact_force() < 1.3 * f_max


def test_free_drive_tracks_command() -> None:
    """v = 0.3 m/s, ω = 0.5 rad/s (package out of the way): steady state within 2 %."""
    plant = MujocoPlant(RobotParams(), ObjectParams(), TS, object_pose=(10.0, 10.0, 0.0))
    plant.reset()
    vel = np.array([plant.step((0.3, 0.5)).robot_velocity for _ in range(30)])
    v, w = vel[-10:].mean(axis=0)
    assert abs(v - 0.3) < 0.02 * 0.3 and abs(w - 0.5) < 0.02 * 0.5, (v, w)


def test_turning_push_sticks_below_and_slides_above_the_friction_limit() -> None:
    """Centred push at v = 0.2: sticking needs |ω/v| ≤ μ_p / p_x (0.15 rad/s here).

    At half the limit the package stays on the bumper (< 3 mm lateral slip in 3 s) and the turn
    rate is tracked within 2 %; at 1.5× the limit it slides (> 30 mm).
    """
    robot, obj = RobotParams(), ObjectParams()
    p_x = robot.bumper_offset + 0.5 * obj.size[0]
    w_limit = obj.mu_pusher / p_x * 0.2
    plant = MujocoPlant(robot, obj, TS)
    slips = []
    for factor in (0.5, 1.5):
        plant.reset()
        for _ in range(10):
            plant.step((0.2, 0.0))
        w = factor * w_limit
        rel0 = None
        for k in range(35):
            meas = plant.step((0.2, w))
            if k == 4:
                rel0 = relative_pose(meas.robot_pose, meas.object_pose)
        rel = relative_pose(meas.robot_pose, meas.object_pose)
        slips.append(abs(rel[1] - rel0[1]))
        if factor < 1:
            assert abs(meas.robot_velocity[1] - w) < 0.02 * w, meas.robot_velocity
    assert slips[0] < 3e-3, f"slip below the limit {slips[0] * 1e3:.2f} mm"
    assert slips[1] > 30e-3, f"slip above the limit {slips[1] * 1e3:.2f} mm"


def test_command_limits_and_ramp() -> None:
    """Commands are clamped to the speed limits and ramped at the acceleration limits."""
    rb = RobotParams()
    plant = MujocoPlant(rb, ObjectParams(), TS, object_pose=(10.0, 10.0, 0.0))
    plant.reset()
    first = plant.step((5.0, 0.0)).robot_velocity[0]
    assert abs(first - rb.max_accel * TS) < 0.1 * rb.max_accel * TS
    for _ in range(60):
        meas = plant.step((5.0, 0.0))
    assert abs(meas.robot_velocity[0] - rb.max_speed) < 0.02 * rb.max_speed
    plant.reset()
    w1 = plant.step((0.0, 50.0)).robot_velocity[1]
    assert abs(w1 - rb.max_ang_accel * TS) < 0.1 * rb.max_ang_accel * TS


def test_reset_places_robot_and_package_at_rest() -> None:
    robot = RobotParams(bumper_offset=0.3, wheel_radius=0.1)
    obj = ObjectParams(size=(0.4, 0.25))
    pose = (0.5, -0.7, 2.5)
    obj_pose = _touching(robot, obj, pose)
    plant = MujocoPlant(robot, obj, TS)
    m0 = plant.reset(pose, obj_pose)
    assert m0.t == 0.0
    np.testing.assert_allclose(m0.robot_pose, pose, atol=2e-4)
    np.testing.assert_allclose(m0.object_pose, obj_pose, atol=2e-4)
    np.testing.assert_allclose(m0.robot_velocity, 0.0, atol=5e-3)
    assert plant.model.body_subtreemass[plant.geometry.base_body] == pytest.approx(robot.mass)
    meas = plant.step((0.0, 0.0))
    assert meas.t == pytest.approx(TS)
    # reset() without poses goes back to the construction-time ones: robot at the origin, the
    # package touching the bumper, 0.3 + 0.2 = 0.5 m ahead.
    m1 = plant.reset()
    assert m1.t == 0.0
    np.testing.assert_allclose(m1.robot_pose, (0.0, 0.0, 0.0), atol=2e-4)
    np.testing.assert_allclose(m1.object_pose, (0.5, 0.0, 0.0), atol=2e-4)


def test_timestep_must_divide_control_period() -> None:
    """Checked at construction, with a message naming both periods."""
    with pytest.raises(ValueError, match=r"Ts \(0\.1 s\) must be a whole multiple of the "
                                         r"physics timestep settings\.timestep \(0\.003 s\)"):
        MujocoPlant(RobotParams(), ObjectParams(), 0.1, MujocoSettings(timestep=0.003))
    with pytest.raises(ValueError, match="whole multiple"):  # shorter than one physics step
        MujocoPlant(RobotParams(), ObjectParams(), 0.001)
    with pytest.raises(ValueError, match="Ts must be > 0"):
        MujocoPlant(RobotParams(), ObjectParams(), 0.0)
    # Ts = 0.05 s with a 5 ms timestep: 10 substeps.
    p = MujocoPlant(RobotParams(), ObjectParams(), 0.05, MujocoSettings(timestep=0.005))
    assert p.substeps == 10 and p.model.opt.timestep == 0.005


def test_step_before_reset_and_bad_arguments() -> None:
    p = MujocoPlant(RobotParams(), ObjectParams(), TS)
    with pytest.raises(RuntimeError, match="reset"):
        p.step((0.1, 0.0))
    p.reset()
    with pytest.raises(ValueError, match="finite"):
        p.step((math.nan, 0.0))
    with pytest.raises(ValueError, match="robot_pose"):
        p.reset(robot_pose=(0.0, 0.0))
    with pytest.raises(ValueError, match="object_pose"):
        MujocoPlant(RobotParams(), ObjectParams(), TS, object_pose=(0.0, math.inf, 0.0))


def test_context_manager_closes(monkeypatch: pytest.MonkeyPatch) -> None:
    """``with`` returns the plant and closes it on exit, also on an exception; close twice is
    harmless."""
    with MujocoPlant(RobotParams(), ObjectParams(), TS) as p:
        assert isinstance(p, MujocoPlant)
        p.reset()
        p.step((0.1, 0.0))
    p.close()  # already closed: a no-op
    reason = _renderer_available()
    if reason:
        pytest.skip(reason)
    from pushmpc.plants import render

    closed = []
    original = render.Recorder.close

    def counting_close(self: render.Recorder) -> None:
        closed.append(self)
        original(self)

    monkeypatch.setattr(render.Recorder, "close", counting_close)
    with pytest.raises(KeyError), MujocoPlant(RobotParams(), ObjectParams(), TS, render=True,
                                              width=32, height=24) as q:
        q.reset()
        assert len(q.frames) == 1
        raise KeyError("boom")
    assert len(closed) == 1  # the renderer was freed on exit
    q.close()
    assert len(closed) == 1  # and not again
    q.reset()  # a closed plant can be reset again: a new renderer
    assert len(q.frames) == 1
    q.close()
    assert len(closed) == 2


def _support_contacts(m: mujoco.MjModel) -> dict[int, tuple[float, np.ndarray, int]]:
    """Per floor_support pair: (normal force [N], friction, condim) at rest, robot far away."""
    d = mujoco.MjData(m)
    d.qpos[m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "base_free")]] = -50
    mujoco.mj_forward(m, d)
    out = {}
    f6 = np.zeros(6)
    for i in range(d.ncon):
        c = d.contact[i]
        names = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, int(g)) for g in c.geom}
        feet = [n for n in names if n.startswith("support")]
        if feet:
            mujoco.mj_contactForce(m, d, i, f6)
            out[int(feet[0][len("support"):])] = (float(f6[0]), c.friction.copy(), int(c.dim))
    return out


@pytest.mark.parametrize("pressure", ["uniform", "corners"])
def test_generated_support_contacts(pressure: str) -> None:
    """One sphere and floor pair per support cell; at rest each carries its share of the
    friction, μ_1 f_n = w_i μ_g m g, with the torsion ratio μ_3/μ_1 = ρ_i (condim 4), or a
    point load (condim 3)."""
    obj = ObjectParams(size=(0.4, 0.3), mass=3.0, mu_ground=0.4, pressure=pressure)
    cells = support_cells(obj)
    m = build_model(RobotParams(), obj)
    assert m.ntendon == 0
    n = len(cells.weights)
    assert n == (4 if pressure == "corners" else 12)
    package = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "package")
    for i in range(n):
        g = _geom(m, f"support{i}")
        assert m.geom_bodyid[g] == package
        assert m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE
        np.testing.assert_allclose(m.geom_pos[g][:2], cells.points[i], atol=1e-12)
        # the sphere dips 1 mm into the floor below the 0.2 m box
        assert m.geom_pos[g][2] - m.geom_size[g][0] == pytest.approx(-0.1 - 1e-3)
    contacts = _support_contacts(m)
    assert sorted(contacts) == list(range(n))
    weight_friction = 0.4 * 3.0 * GRAVITY  # 11.772 N
    total = 0.0
    for i, (fn, mu, dim) in contacts.items():
        assert fn > 0
        assert mu[0] * fn == pytest.approx(cells.weights[i] * weight_friction, rel=1e-9)
        total += mu[0] * fn
        if pressure == "corners":
            assert dim == 3
        else:
            assert dim == 4
            assert mu[2] / mu[0] == pytest.approx(cells.spin_radii[i], rel=1e-9)
            assert mu[2] == pytest.approx(1.05e-5, rel=1e-9)  # above MuJoCo's 1e-5 floor
    assert total == pytest.approx(weight_friction, rel=1e-12)


def test_support_normal_force_is_constant_while_sliding() -> None:
    """The normal direction is no degree of freedom: sliding at 0.2 m/s while turning changes
    the support normal forces by less than 0.3 % (the elliptic cone's coupling, kept small)."""
    plant = _lone_package(ObjectParams())
    m, d, g = plant.model, plant.data, plant.geometry
    rest = {k: v[0] for k, v in _support_contacts(m).items()}
    d.qvel[g.package_qvel:g.package_qvel + 3] = (0.2, 0.05, 0.3)
    worst = 0.0
    f6 = np.zeros(6)
    for _ in range(20):
        mujoco.mj_step(m, d)
        for i in range(d.ncon):
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, int(d.contact[i].geom[1]))
            if name.startswith("support"):
                mujoco.mj_contactForce(m, d, i, f6)
                worst = max(worst, abs(f6[0] / rest[int(name[7:])] - 1.0))
    assert 0.0 < worst < 3e-3, worst


def _geom(m: mujoco.MjModel, name: str) -> int:
    return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)


def test_body_size_from_robot_params() -> None:
    """The chassis box, caster and chassis inertia follow RobotParams.body_*."""
    r = 0.0975  # wheel radius
    m = build_model(RobotParams(), ObjectParams())
    ch = _geom(m, "chassis")
    # 455 mm long (front 0.2275 m, before the bumper plate at 0.23 m), 0.27 m between the
    # wheels, 60 mm ... 237 mm above the floor.
    np.testing.assert_allclose(m.geom_size[ch], (0.2275, 0.135, 0.0885), rtol=1e-12)
    np.testing.assert_allclose(m.geom_pos[ch], (0.0, 0.0, 0.1485 - r), atol=1e-12)

    m = build_model(RobotParams(body_length=0.6, body_width=0.5, body_height=0.3), ObjectParams())
    ch = _geom(m, "chassis")
    # Back at -0.3 m; the front stops 20 mm behind the bumper face: 0.25 - 0.02 = 0.23 m.
    np.testing.assert_allclose(m.geom_size[ch], (0.265, 0.135, 0.12), rtol=1e-12)
    np.testing.assert_allclose(m.geom_pos[ch], (-0.035, 0.0, 0.18 - r), atol=1e-12)
    # The caster (radius 37.5 mm) sits at the back end: -0.3 + 0.0375.
    assert m.geom_pos[_geom(m, "caster")][0] == pytest.approx(-0.2625)
    # Chassis 9 kg - 2 × 0.45 kg wheels - 0.18 kg bumper = 7.92 kg, inertia of a
    # 0.6 × 0.5 × 0.18 m box: 7.92/12 · (b² + c², a² + c², a² + b²).
    base = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "base")
    np.testing.assert_allclose(m.body_inertia[base], (0.186384, 0.258984, 0.4026), rtol=1e-9)


def test_xml_placeholders_are_the_defaults() -> None:
    """The stand-alone pioneer3dx.xml/scene.xml values are those the defaults compile to."""
    raw = mujoco.MjModel.from_xml_path(str(assets_dir() / "scene.xml"))
    built = build_model(RobotParams(), ObjectParams())
    assert raw.ntendon == built.ntendon == 0
    assert raw.npair == 2 and built.npair == 2 + 12  # the support pairs are generated
    for name in ("chassis", "top_plate", "bumper", "caster", "left_wheel", "right_wheel",
                 "left_wheel_visual", "package_box"):
        g_raw, g_built = _geom(raw, name), _geom(built, name)
        np.testing.assert_allclose(raw.geom_size[g_raw], built.geom_size[g_built], atol=1e-9)
        np.testing.assert_allclose(raw.geom_pos[g_raw], built.geom_pos[g_built], atol=1e-9)
    np.testing.assert_allclose(raw.body_mass, built.body_mass, atol=1e-9)
    np.testing.assert_allclose(raw.body_inertia, built.body_inertia, rtol=2e-3)


def test_bit_identical_repeats() -> None:
    """Same parameters and inputs: identical measurements, across plants and across resets."""
    cmds = [(0.2, 0.0)] * 5 + [(0.2, 0.1)] * 10 + [(0.1, -0.2)] * 5

    def run(p: MujocoPlant) -> np.ndarray:
        meas = [p.reset()]
        meas += [p.step(c) for c in cmds]
        return np.array([np.r_[m.t, m.robot_pose, m.robot_velocity, m.object_pose]
                         for m in meas])

    def make() -> MujocoPlant:
        return MujocoPlant(RobotParams(), ObjectParams(), TS, robot_pose=(0.0, 0.0, 0.3))

    a, b = make(), make()
    first = run(a)
    assert (first == run(b)).all()
    assert (first == run(a)).all()


def _renderer_available() -> str | None:
    try:
        r = mujoco.Renderer(mujoco.MjModel.from_xml_string("<mujoco/>"), 16, 16)
        r.close()
    except Exception as exc:  # no GL backend on this machine
        return f"no offscreen GL backend (MUJOCO_GL={os.environ.get('MUJOCO_GL')}): {exc}"
    return None


def test_render_frames_and_video(tmp_path) -> None:
    reason = _renderer_available()
    if reason:
        pytest.skip(reason)
    from pushmpc.plants.render import write_video

    robot, obj = RobotParams(), ObjectParams()
    with MujocoPlant(robot, obj, TS, render=True, width=320, height=240,
                     robot_pose=(0.0, 0.0, 0.3)) as p:
        p.reset()
        for _ in range(3):
            p.step((0.2, 0.1))
        frames = p.frames
    assert len(frames) == 4  # t = 0 and one per control step
    for f in frames:
        assert f.shape == (240, 320, 3) and f.dtype == np.uint8
        assert f.std() > 5.0  # floor checker, robot and package: not a uniform image
    assert np.abs(frames[-1].astype(int) - frames[0].astype(int)).sum() > 0  # the scene moved
    out = write_video(frames, tmp_path / "push.mp4", fps=10)
    assert out.exists() and out.stat().st_size > 0
    # A fixed camera and a frame rate other than the control rate: 20 fps over 0.5 s.
    with MujocoPlant(robot, obj, TS, render=True, width=160, height=120, fps=20,
                     camera="overview", object_pose=(0.4, 0.0, 0.0)) as q:
        q.reset()
        for _ in range(5):
            q.step((0.2, 0.0))
        assert len(q.frames) == 11
