"""MuJoCo plant: friction identification, pushing, command tracking, determinism, rendering.

Every test checks numbers against an independent reference: the closed-form limit surface of
:class:`pushmpc.model.limit_surface.LimitSurface`, the corner-support torque ``μ m g √(L²+W²)/2``,
rigid-attachment kinematics and the commanded velocities.
"""

from __future__ import annotations

import math
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np
import pytest

from pushmpc.geometry import relative_pose
from pushmpc.model.limit_surface import GRAVITY, LimitSurface
from pushmpc.plants.base import Plant, make_plant
from pushmpc.plants.mujoco_plant import MujocoPlant, support_points
from pushmpc.scenario import Scenario, scenario_from_dict


def _scenario(obj: dict | None = None, robot: dict | None = None,
              mj: dict | None = None) -> Scenario:
    data: dict = {"plant": "mujoco", "task": {"segments": [{"kind": "line", "length": 2.0}]}}
    if obj:
        data["object"] = obj
    if robot:
        data["robot"] = robot
    if mj:
        data["mujoco"] = mj
    return scenario_from_dict(data)


def _touching(sc: Scenario, robot_pose: tuple[float, float, float]) -> np.ndarray:
    """Package pose centred on the bumper, its rear face touching it."""
    x, y, th = robot_pose
    d = sc.robot.bumper_offset + 0.5 * sc.object.size[0]
    return np.array([x + d * math.cos(th), y + d * math.sin(th), th])


def _breakaway(plant: MujocoPlant, sc: Scenario, kind: str, ref: float,
               angle: float = 0.0) -> float:
    """Smallest slowly ramped load (pure force through the centre at ``angle``, or pure torque)
    at which the package breaks away, as a fraction of ``ref``.

    The load rises to 0.85 ref in 0.5 s, then by 4 % of ref per second; breakaway is the first
    instant the centre moves at 1 mm/s (force) or the footprint's corner at 1 mm/s (torque). The
    detection lag is below 0.5 % of ref.
    """
    plant.reset(sc, [-5.0, 0.0, 0.0], [0.0, 0.0, 0.0])  # robot far away
    m, d, g = plant.model, plant.data, plant.geometry
    b, qv = g.package_body, g.package_qvel
    corner = 0.5 * math.hypot(*sc.object.size)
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
            d.xfrc_applied[b] = 0.0
            return load / ref
    raise AssertionError(f"no breakaway up to {load / ref:.3f} of the reference {kind}")


@pytest.fixture(scope="module")
def plant() -> MujocoPlant:
    p = MujocoPlant()
    yield p
    p.close()


def test_make_plant_and_protocol() -> None:
    p = make_plant("mujoco")
    assert isinstance(p, MujocoPlant)
    assert isinstance(p, Plant)
    assert p.name == "mujoco"


@pytest.mark.parametrize("size", [(0.3, 0.3), (0.45, 0.25)])
def test_support_points_reproduce_uniform_pressure_radius(size: tuple[float, float]) -> None:
    """All four points at the footprint's mean distance from the centre, m_max / (μ m g)."""
    sc = _scenario(obj={"size": list(size)})
    ls = LimitSurface.rectangle(*size, sc.object.mass, sc.object.mu_ground)
    r = np.hypot(*support_points(sc.object).T)
    np.testing.assert_allclose(r, ls.m_max / ls.f_max, rtol=1e-12)
    if size[0] == size[1]:  # DESIGN.md §3: half-width 0.3826 a / √2 for a square of side a
        np.testing.assert_allclose(np.abs(support_points(sc.object)), 0.38260 * 0.3 / math.sqrt(2),
                                   rtol=1e-4)


@pytest.mark.parametrize(("size", "mass", "mu"), [((0.3, 0.3), 2.0, 0.5), ((0.45, 0.25), 5.0, 0.3)])
def test_identification_uniform_pressure(plant: MujocoPlant, size: tuple[float, float],
                                         mass: float, mu: float) -> None:
    """Measured breakaway force (three directions) and torque within 5 % of the closed form."""
    sc = _scenario(obj={"size": list(size), "mass": mass, "mu_ground": mu})
    ls = LimitSurface.rectangle(*size, mass, mu)
    for angle in (0.0, math.pi / 7, math.pi / 4):
        f = _breakaway(plant, sc, "force", ls.f_max, angle)
        assert abs(f - 1.0) < 0.05, f"force at {angle:.2f} rad: {f:.4f} f_max"
    t = _breakaway(plant, sc, "torque", ls.m_max)
    assert abs(t - 1.0) < 0.05, f"torque: {t:.4f} m_max"


def test_identification_corner_support(plant: MujocoPlant) -> None:
    """pressure = "corners": torque μ m g √(L² + W²)/2 and force μ m g, within 5 %."""
    size, mass, mu = (0.4, 0.3), 3.0, 0.4
    sc = _scenario(obj={"size": list(size), "mass": mass, "mu_ground": mu, "pressure": "corners"})
    f_max = mu * mass * GRAVITY
    m_corner = f_max * 0.5 * math.hypot(*size)
    assert abs(_breakaway(plant, sc, "force", f_max) - 1.0) < 0.05
    assert abs(_breakaway(plant, sc, "torque", m_corner) - 1.0) < 0.05
    # Sanity: the corner value really differs from the uniform one (by 1.7× for this box).
    assert m_corner / LimitSurface.rectangle(*size, mass, mu).m_max > 1.6


def test_no_creep_below_friction_limit(plant: MujocoPlant) -> None:
    """A push of 0.95 f_max held for 3 s moves the package by less than 0.1 mm."""
    sc = _scenario()
    plant.reset(sc, [-5.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    m, d, g = plant.model, plant.data, plant.geometry
    f = 0.95 * LimitSurface.rectangle(0.3, 0.3, 2.0, 0.5).f_max
    x0 = d.qpos[g.package_qpos]
    for i in range(1500):
        d.xfrc_applied[g.package_body, 0] = f * min(1.0, i / 100)
        mujoco.mj_step(m, d)
    assert abs(d.qpos[g.package_qpos] - x0) < 1e-4


def test_coasting_package_stops_like_coulomb(plant: MujocoPlant) -> None:
    """Kinetic friction is dry friction: from 0.2 m/s the package stops after v²/(2 μ g)."""
    sc = _scenario()
    plant.reset(sc, [-5.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    m, d, g = plant.model, plant.data, plant.geometry
    d.qvel[g.package_qvel] = 0.2
    x0 = d.qpos[g.package_qpos]
    mujoco.mj_step(m, d, nstep=200)
    expected = 0.2**2 / (2 * sc.object.mu_ground * GRAVITY)
    assert abs(d.qvel[g.package_qvel]) < 1e-6
    assert abs((d.qpos[g.package_qpos] - x0) - expected) < 0.05 * expected


def test_straight_push_keeps_package_centred(plant: MujocoPlant) -> None:
    """v = 0.2 m/s over 2 m at a 0.5 rad heading: lateral drift < 5 mm, yaw < 1°, v within 2 %."""
    sc = _scenario()
    th0 = 0.5
    m0 = plant.reset(sc, [1.0, -2.0, th0], _touching(sc, (1.0, -2.0, th0)))
    c, s = math.cos(th0), math.sin(th0)

    def lateral(meas) -> float:  # object offset from the robot's line, initial heading frame
        dx, dy = meas.object_pose[:2] - meas.robot_pose[:2]
        return -s * dx + c * dy

    lat0, yaw0 = lateral(m0), m0.object_pose[2]
    travelled, worst_lat, worst_yaw, speeds = 0.0, 0.0, 0.0, []
    while travelled < 2.0:
        meas = plant.step(0.2, 0.0)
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


def test_free_drive_tracks_command(plant: MujocoPlant) -> None:
    """v = 0.3 m/s, ω = 0.5 rad/s (package out of the way): steady state within 2 %."""
    sc = _scenario()
    plant.reset(sc, [0.0, 0.0, 0.0], [10.0, 10.0, 0.0])
    vel = np.array([plant.step(0.3, 0.5).robot_velocity for _ in range(30)])
    v, w = vel[-10:].mean(axis=0)
    assert abs(v - 0.3) < 0.02 * 0.3 and abs(w - 0.5) < 0.02 * 0.5, (v, w)


def test_turning_push_sticks_below_and_slides_above_the_friction_limit(
        plant: MujocoPlant) -> None:
    """Centred push at v = 0.2: sticking needs |ω/v| ≤ μ_p / p_x (0.15 rad/s here).

    At half the limit the package stays on the bumper (< 3 mm lateral slip in 3 s) and the turn
    rate is tracked within 2 %; at 1.5× the limit it slides (> 30 mm).
    """
    sc = _scenario()
    p_x = sc.robot.bumper_offset + 0.5 * sc.object.size[0]
    w_limit = sc.object.mu_pusher / p_x * 0.2
    slips = []
    for factor in (0.5, 1.5):
        plant.reset(sc, [0.0, 0.0, 0.0], _touching(sc, (0.0, 0.0, 0.0)))
        for _ in range(10):
            plant.step(0.2, 0.0)
        w = factor * w_limit
        rel0 = None
        for k in range(35):
            meas = plant.step(0.2, w)
            if k == 4:
                rel0 = relative_pose(meas.robot_pose, meas.object_pose)
        rel = relative_pose(meas.robot_pose, meas.object_pose)
        slips.append(abs(rel[1] - rel0[1]))
        if factor < 1:
            assert abs(meas.robot_velocity[1] - w) < 0.02 * w, meas.robot_velocity
    assert slips[0] < 3e-3, f"slip below the limit {slips[0] * 1e3:.2f} mm"
    assert slips[1] > 30e-3, f"slip above the limit {slips[1] * 1e3:.2f} mm"


def test_command_limits_and_ramp(plant: MujocoPlant) -> None:
    """Commands are clamped to the speed limits and ramped at the acceleration limits."""
    sc = _scenario()
    rb = sc.robot
    plant.reset(sc, [0.0, 0.0, 0.0], [10.0, 10.0, 0.0])
    first = plant.step(5.0, 0.0).robot_velocity[0]
    assert abs(first - rb.max_accel * sc.controller.Ts) < 0.1 * rb.max_accel * sc.controller.Ts
    for _ in range(60):
        meas = plant.step(5.0, 0.0)
    assert abs(meas.robot_velocity[0] - rb.max_speed) < 0.02 * rb.max_speed
    plant.reset(sc, [0.0, 0.0, 0.0], [10.0, 10.0, 0.0])
    w1 = plant.step(0.0, 50.0).robot_velocity[1]
    assert abs(w1 - rb.max_ang_accel * sc.controller.Ts) < 0.1 * rb.max_ang_accel * 0.1


def test_reset_places_robot_and_package_at_rest(plant: MujocoPlant) -> None:
    sc = _scenario(obj={"size": [0.4, 0.25]}, robot={"bumper_offset": 0.3, "wheel_radius": 0.1})
    pose = (0.5, -0.7, 2.5)
    obj = _touching(sc, pose)
    m0 = plant.reset(sc, pose, obj)
    assert m0.t == 0.0
    np.testing.assert_allclose(m0.robot_pose, pose, atol=2e-4)
    np.testing.assert_allclose(m0.object_pose, obj, atol=2e-4)
    np.testing.assert_allclose(m0.robot_velocity, 0.0, atol=5e-3)
    assert plant.model.body_subtreemass[plant.geometry.base_body] == pytest.approx(sc.robot.mass)
    meas = plant.step(0.0, 0.0)
    assert meas.t == pytest.approx(sc.controller.Ts)


def test_timestep_must_divide_control_period() -> None:
    sc = _scenario(mj={"timestep": 0.003})
    with pytest.raises(ValueError, match="whole multiple"):
        MujocoPlant().reset(sc, [0, 0, 0], [1, 0, 0])


def test_bit_identical_repeats() -> None:
    """Same scenario and inputs: identical measurements, across plants and across resets."""
    sc = _scenario()
    cmds = [(0.2, 0.0)] * 5 + [(0.2, 0.1)] * 10 + [(0.1, -0.2)] * 5

    def run(p: MujocoPlant) -> np.ndarray:
        meas = [p.reset(sc, [0.0, 0.0, 0.3], _touching(sc, (0.0, 0.0, 0.3)))]
        meas += [p.step(v, w) for v, w in cmds]
        return np.array([np.r_[m.t, m.robot_pose, m.robot_velocity, m.object_pose]
                         for m in meas])

    a, b = MujocoPlant(), MujocoPlant()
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

    sc = _scenario()
    p = MujocoPlant(render=True, width=320, height=240)
    p.reset(sc, [0.0, 0.0, 0.3], _touching(sc, (0.0, 0.0, 0.3)))
    for _ in range(3):
        p.step(0.2, 0.1)
    frames = p.frames
    assert len(frames) == 4  # t = 0 and one per control step
    for f in frames:
        assert f.shape == (240, 320, 3) and f.dtype == np.uint8
        assert f.std() > 5.0  # floor checker, robot and package: not a uniform image
    assert np.abs(frames[-1].astype(int) - frames[0].astype(int)).sum() > 0  # the scene moved
    out = write_video(frames, tmp_path / "push.mp4", fps=10)
    assert out.exists() and out.stat().st_size > 0
    p.close()
    # A fixed camera and a frame rate other than the control rate: 20 fps over 0.5 s.
    q = MujocoPlant(render=True, width=160, height=120, fps=20, camera="overview")
    q.reset(sc, [0.0, 0.0, 0.0], [0.4, 0.0, 0.0])
    for _ in range(5):
        q.step(0.2, 0.0)
    assert len(q.frames) == 11
    q.close()
