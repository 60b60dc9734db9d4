"""Quasi-static pushing plant: numbers from closed forms, an independent LCP, and invariants.

Conventions: robot frame x forward, y left; bumper face at x = b = bumper_offset, |y| <= h.
With the robot at the origin heading 0 the robot frame is the world frame.
"""

from __future__ import annotations

import ast
import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from pushmpc.geometry import bumper_gap, relative_pose
from pushmpc.model.limit_surface import LimitSurface
from pushmpc.plants.base import Plant, make_plant
from pushmpc.plants.quasistatic import MODE_NAMES, QuasiStaticPlant
from pushmpc.scenario import Scenario, scenario_from_dict

B = 0.25  # default bumper_offset [m]
H = 0.20  # half the default bumper_width [m]


def make_scenario(obj: dict | None = None, robot: dict | None = None,
                  controller: dict | None = None) -> Scenario:
    data: dict = {"object": obj or {}, "task": {"segments": [{"kind": "line", "length": 2.0}]}}
    if robot:
        data["robot"] = robot
    if controller:
        data["controller"] = controller
    return scenario_from_dict(data)


def ls_ratio(sc: Scenario) -> float:
    """k = (f_max / m_max)²: the twist is parallel to diag(1, 1, k) · w."""
    o = sc.object
    if o.pressure == "uniform":
        ls = LimitSurface.rectangle(o.size[0], o.size[1], o.mass, o.mu_ground)
        return (ls.f_max / ls.m_max) ** 2
    return 1.0 / (0.5 * math.hypot(*o.size)) ** 2


def corner_pose(phi: float, c: float, size: tuple[float, float] = (0.3, 0.3)) -> np.ndarray:
    """Box pose with heading phi (|phi| < π/4) whose rearmost corner touches the bumper at y=c."""
    ha, hc = 0.5 * size[0], 0.5 * size[1]
    local = np.array([-ha, math.copysign(hc, phi)])
    rot = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])
    centre = np.array([B, c]) - rot @ local
    return np.array([centre[0], centre[1], phi])


def unit(x: np.ndarray) -> np.ndarray:
    return x / np.linalg.norm(x)


# ------------------------------------------------------------------------- reference LCP
def reference_twists(v: float, w: float, centre: np.ndarray, contacts: list, mu: float,
                     k: float) -> list[np.ndarray]:
    """All object twists solving the quasi-static contact LCP, by enumerating every basis.

    Independent of the plant's mode logic: Coulomb friction with the 2-D cone written exactly by
    its two edges (Stewart–Trinkle form), V = diag(1, 1, k) Σ Jᵢᵀ fᵢ,
    0 ≤ λₙ ⊥ n·v_rel ≥ 0, 0 ≤ β± ⊥ γ ± t·v_rel ≥ 0, 0 ≤ γ ⊥ μ λₙ − β⁺ − β⁻ ≥ 0.
    """
    Hp = np.diag([1.0, 1.0, k])
    m = len(contacts)
    cols = []
    for q, n in contacts:
        q = np.asarray(q, float)
        n = np.asarray(n, float)
        t = np.array([-n[1], n[0]])
        r = q - centre
        J = np.array([[1.0, 0.0, -r[1]], [0.0, 1.0, r[0]]])
        u = np.array([v - w * q[1], w * q[0]])  # bumper point velocity
        cols.append((J, n, t, u))
    # generalised force directions (wrenches) for lambda_n, beta+, beta-
    Wn = np.column_stack([J.T @ n for J, n, t, u in cols])
    Wp = np.column_stack([J.T @ t for J, n, t, u in cols])
    Wall = np.hstack([Wn, Wp, -Wp])  # 3 x 3m
    Vmap = Hp @ Wall  # twist per unit force variable
    N = np.vstack([n @ J for J, n, t, u in cols])  # m x 3: normal velocity rows
    T = np.vstack([t @ J for J, n, t, u in cols])
    un = np.array([n @ u for J, n, t, u in cols])
    ut = np.array([t @ u for J, n, t, u in cols])
    Im = np.eye(m)
    Z = np.zeros((m, m))
    # z = (ln, bp, bm, g); w = M z + q
    M = np.block([
        [N @ Vmap, Z],
        [T @ Vmap, Im],
        [-T @ Vmap, Im],
        [np.hstack([mu * Im, -Im, -Im]), Z],
    ])
    qv = np.concatenate([-un, -ut, ut, np.zeros(m)])
    nz = 4 * m
    out = []
    scale = abs(v) + abs(w) + 1e-300
    for basis in itertools.product([False, True], repeat=nz):
        S = np.array(basis)
        z = np.zeros(nz)
        if S.any():
            A = M[np.ix_(S, S)]
            zs, *_ = np.linalg.lstsq(A, -qv[S], rcond=None)
            if np.linalg.norm(A @ zs + qv[S]) > 1e-10 * scale:
                continue
            z[S] = zs
        wv = M @ z + qv
        if (z < -1e-10 * scale).any() or (wv < -1e-10 * scale).any():
            continue
        out.append(Vmap @ z[: 3 * m])
    return out


def check_against_reference(plant: QuasiStaticPlant, sc: Scenario, v: float, w: float,
                            contacts: list) -> str:
    st = plant.instantaneous(v, w)
    centre = st.object_pose[:2]
    refs = reference_twists(v, w, centre, contacts, sc.object.mu_pusher, ls_ratio(sc))
    assert refs, "reference LCP found no solution"
    scale = max(np.linalg.norm(refs[0]), abs(v) + abs(w))
    for r in refs:  # the twist is unique
        assert np.linalg.norm(r - refs[0]) <= 1e-8 * scale
    np.testing.assert_allclose(st.object_twist, refs[0], atol=1e-9 * scale, rtol=0)
    return st.mode


# ------------------------------------------------------------------------------ tests
def test_plant_is_independent_of_the_controller_model() -> None:
    """The plant imports only the friction law, the plant protocol and the scenario schema."""
    import pushmpc.plants.quasistatic as mod

    tree = ast.parse(Path(mod.__file__).read_text(encoding="utf-8"))
    imported = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            imported.add(node.module)
        elif isinstance(node, ast.Import):
            imported.update(a.name for a in node.names)
    ours = {m for m in imported if m.startswith("pushmpc")}
    assert ours <= {"pushmpc.model.limit_surface", "pushmpc.plants.base", "pushmpc.scenario"}


def test_protocol_and_factory() -> None:
    plant = make_plant("quasistatic")
    assert isinstance(plant, QuasiStaticPlant)
    assert isinstance(plant, Plant)
    assert plant.name == "quasistatic"
    plant.close()


@pytest.mark.parametrize("heading", [0.0, 0.7])
def test_centred_straight_push_is_rigid(heading: float) -> None:
    sc = make_scenario()
    plant = QuasiStaticPlant()
    c, s = math.cos(heading), math.sin(heading)
    r0 = np.array([0.0, 0.0, heading])
    o0 = np.array([0.4 * c, 0.4 * s, heading])
    m = plant.reset(sc, r0, o0)
    rel0 = relative_pose(m.robot_pose, m.object_pose)
    for _ in range(300):
        m = plant.step(0.2, 0.0)
        assert plant.contact.mode == "line-stick"
    d_robot = m.robot_pose[:2] - r0[:2]
    d_obj = m.object_pose[:2] - o0[:2]
    lateral = -s * d_obj[0] + c * d_obj[1]
    assert abs(lateral) < 1e-9
    assert abs(m.object_pose[2] - heading) < 1e-9
    np.testing.assert_allclose(d_obj, d_robot, atol=1e-12, rtol=0)
    np.testing.assert_allclose(relative_pose(m.robot_pose, m.object_pose), rel0, atol=1e-12)
    # Robot ramps at max_accel (0.3 m/s²) to 0.2 m/s: distance 0.2·30 − 0.2²/(2·0.3).
    assert m.t == pytest.approx(30.0, abs=1e-12)
    assert np.hypot(*d_robot) == pytest.approx(6.0 - 0.04 / 0.6, abs=1e-11)
    np.testing.assert_allclose(m.robot_velocity, [0.2, 0.0], atol=1e-15)


def test_velocity_follows_command_under_limits() -> None:
    sc = make_scenario()
    plant = QuasiStaticPlant()
    plant.reset(sc, [0, 0, 0], [3.0, 0, 0])
    m = plant.step(0.2, 1.0)
    assert m.robot_velocity[0] == pytest.approx(0.3 * 0.1, abs=1e-15)
    assert m.robot_velocity[1] == pytest.approx(math.radians(100.0) * 0.1, abs=1e-15)
    assert m.robot_pose[2] == pytest.approx(0.5 * math.radians(100.0) * 0.1**2, abs=1e-15)
    for _ in range(100):
        m = plant.step(50.0, -50.0)  # clamped to max_speed, max_turn_rate
    assert m.robot_velocity[0] == pytest.approx(1.2, abs=1e-15)
    assert m.robot_velocity[1] == pytest.approx(-math.radians(300.0), abs=1e-15)


def test_corner_push_sticking_matches_closed_form() -> None:
    """A box corner pushed by the bumper at lateral offset c, sticking.

    Contact force f = (f_x, f_y) at r = corner − centre, wrench w = (f_x, f_y, r_x f_y − r_y f_x),
    twist V = H' w with H' = diag(1, 1, k), k = (f_max/m_max)². Sticking: the corner moves with
    the bumper, (V_x − V_θ r_y, V_y + V_θ r_x) = (v, 0). Solving by hand,
    f ∝ (1 + k r_x², k r_x r_y) and V ∝ (1 + k r_x², k r_x r_y, −k r_y).
    """
    sc = make_scenario({"mu_pusher": 0.8})
    k = ls_ratio(sc)
    plant = QuasiStaticPlant()
    pose = corner_pose(0.3, 0.05)
    plant.reset(sc, [0, 0, 0], pose)
    corner = np.array([B, 0.05])
    rx, ry = corner - pose[:2]
    f = np.array([1 + k * rx * rx, k * rx * ry])
    assert abs(f[1]) <= 0.8 * f[0]  # inside the friction cone: it sticks
    expected = np.array([1 + k * rx * rx, k * rx * ry, -k * ry])
    st = plant.instantaneous(0.2, 0.0)
    assert st.mode == "point-stick"
    np.testing.assert_allclose(st.points, [corner], atol=1e-15)
    np.testing.assert_allclose(unit(st.object_twist), unit(expected), rtol=0, atol=1e-12)
    # The reported wrench is a force through the corner, on the limit surface, with V ∥ H w.
    ls = plant.limit_surface
    Fx, Fy, tau = st.wrench
    assert tau == pytest.approx(rx * Fy - ry * Fx, abs=1e-12)
    assert st.wrench @ ls.matrix @ st.wrench == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(unit(ls.matrix @ st.wrench), unit(expected), atol=1e-12)
    # Measured: the pose change over the first 1 ms control period has the same direction.
    sc_fast = make_scenario({"mu_pusher": 0.8}, controller={"Ts": 0.001})
    plant.reset(sc_fast, [0, 0, 0], pose)
    m = plant.step(0.2, 0.0)
    dpose = m.object_pose - pose
    np.testing.assert_allclose(unit(dpose), unit(expected), rtol=0, atol=2e-6)


def test_corner_push_sliding_is_on_the_cone_edge() -> None:
    """Same corner push with μ = 0.1: the force leaves the cone, so the corner slides with the
    force on the cone edge opposing the slip, and the normal velocity still matches."""
    sc = make_scenario({"mu_pusher": 0.1})
    k = ls_ratio(sc)
    plant = QuasiStaticPlant()
    pose = corner_pose(0.3, 0.05)
    plant.reset(sc, [0, 0, 0], pose)
    rx, ry = np.array([B, 0.05]) - pose[:2]
    assert abs(k * rx * ry) > 0.1 * (1 + k * rx * rx)  # sticking force outside the cone
    st = plant.instantaneous(0.2, 0.0)
    assert st.mode.startswith("point-slide")
    (fx, fy), = st.forces
    assert abs(fy) == pytest.approx(0.1 * fx, rel=1e-12)
    assert np.sign(fy) == -np.sign(st.slip)  # friction opposes the slip
    Vx, Vy, Vt = st.object_twist
    assert Vx - Vt * ry == pytest.approx(0.2, abs=1e-12)  # no penetration, no separation
    assert Vy + Vt * rx == pytest.approx(st.slip, abs=1e-12)
    w = np.array([fx, fy, rx * fy - ry * fx])
    np.testing.assert_allclose(unit(st.object_twist), unit(np.diag([1, 1, k]) @ w), atol=1e-12)


def test_overhanging_box_pivots_on_the_bumper_end() -> None:
    """Box centre beyond the bumper end (p_y = 0.28 > h): the line contact cannot hold the
    torque, the box pivots on the bumper end (b, h) and turns towards the robot's side."""
    sc = make_scenario({"mu_pusher": 0.8})
    k = ls_ratio(sc)
    plant = QuasiStaticPlant()
    pose = np.array([0.4, 0.28, 0.0])
    plant.reset(sc, [0, 0, 0], pose)
    st = plant.instantaneous(0.2, 0.0)
    assert st.mode == "point-stick"
    np.testing.assert_allclose(st.points, [[B, H]], atol=1e-15)
    rx, ry = B - 0.4, H - 0.28
    expected = np.array([1 + k * rx * rx, k * rx * ry, -k * ry])
    np.testing.assert_allclose(unit(st.object_twist), unit(expected), atol=1e-12)
    assert st.object_twist[2] > 0
    m = None
    for _ in range(10):
        m = plant.step(0.2, 0.0)
    assert m.object_pose[2] > 0.05  # it rotated (counter-clockwise) by more than 3°


def test_offset_box_with_centre_inside_overlap_translates() -> None:
    """Aligned box offset by 0.1 m: its centre is within the contact overlap, so the normal
    force can act through it and the box translates without turning (line contact sticks)."""
    sc = make_scenario()
    plant = QuasiStaticPlant()
    plant.reset(sc, [0, 0, 0], [0.4, 0.1, 0.0])
    st = plant.instantaneous(0.2, 0.0)
    assert st.mode == "line-stick"
    np.testing.assert_allclose(st.points, [[B, -0.05], [B, H]], atol=1e-15)
    m = None
    for _ in range(50):
        m = plant.step(0.2, 0.0)
    assert m.object_pose[1] == 0.1 and m.object_pose[2] == 0.0


def test_modes_match_independent_lcp() -> None:
    """Random aligned, corner and bumper-end configurations and robot twists (120 × 4): the
    plant's object twist equals the unique solution of the enumerated LCP."""
    rng = np.random.default_rng(2024)
    seen = set()
    for trial in range(120):
        mu = float(rng.choice([0.0, 0.15, 0.3, 0.6, 1.0]))
        pressure = "corners" if trial % 3 == 0 else "uniform"
        size = (float(rng.uniform(0.15, 0.6)), float(rng.uniform(0.15, 0.6)))
        sc = make_scenario({"mu_pusher": mu, "pressure": pressure, "size": list(size)})
        ha, hc = 0.5 * size[0], 0.5 * size[1]
        plant = QuasiStaticPlant()
        kind = trial % 3
        if kind == 0:  # aligned: line contact on the overlap
            py = float(rng.uniform(-(H + hc) + 0.02, H + hc - 0.02))
            pose = np.array([B + ha, py, 0.0])
            lo, hi = max(py - hc, -H), min(py + hc, H)
            contacts = [((B, lo), (1.0, 0.0)), ((B, hi), (1.0, 0.0))]
        elif kind == 1:  # rotated: rearmost corner on the bumper
            phi = float(rng.choice([-1, 1]) * rng.uniform(0.05, 0.7))
            c = float(rng.uniform(-H + 0.01, H - 0.01))
            pose = corner_pose(phi, c, size)
            contacts = [((B, c), (1.0, 0.0))]
        else:  # rotated: the bumper end (b, h) on the rear face
            phi = float(rng.uniform(0.05, 0.7))
            tau = float(rng.uniform(-hc + 0.01, hc - 0.01))
            e1 = np.array([math.cos(phi), math.sin(phi)])
            e2 = np.array([-math.sin(phi), math.cos(phi)])
            centre = np.array([B, H]) + ha * e1 - tau * e2
            pose = np.array([centre[0], centre[1], phi])
            contacts = [((B, H), tuple(e1))]
        plant.reset(sc, [0, 0, 0], pose)
        st = plant.instantaneous(1.0, 0.0)
        np.testing.assert_allclose(st.candidates, [q for q, _ in contacts], atol=1e-12)
        np.testing.assert_allclose(st.normals[0], contacts[0][1], atol=1e-12)
        for _ in range(4):
            v = float(rng.uniform(-0.1, 0.4))
            w = float(rng.uniform(-1.5, 1.5))
            seen.add(check_against_reference(plant, sc, v, w, contacts))
    assert {"line-stick", "point-stick", "separated"} <= seen
    assert any(m.startswith("line-slide") for m in seen)
    assert any(m.startswith("point-slide") for m in seen)


def _turn(radius: float, sign: float = 1.0, seconds: float = 3.0) -> tuple[float, set]:
    """Centred 0.3 m box, b = 0.25 (p_x = 0.4), μ = 0.3: ramp up straight, then turn at
    ω = ±v/R. Returns the change of the box's lateral position in the robot frame."""
    sc = make_scenario({"mu_pusher": 0.3})
    plant = QuasiStaticPlant()
    plant.reset(sc, [0, 0, 0], [0.4, 0.0, 0.0])
    m = None
    for _ in range(10):
        m = plant.step(0.2, 0.0)
    py0 = relative_pose(m.robot_pose, m.object_pose)[1]
    modes = set()
    for _ in range(round(seconds / 0.1)):
        m = plant.step(0.2, sign * 0.2 / radius)
        modes.add(plant.contact.mode)
    return relative_pose(m.robot_pose, m.object_pose)[1] - py0, modes


def test_turn_inside_motion_cone_sticks() -> None:
    dpy, modes = _turn(2.0)
    assert abs(dpy) < 1e-6
    assert modes == {"line-stick"}
    r_min = 0.4 / 0.3  # sticking limit |ω/v| <= μ / p_x (DESIGN §2)
    dpy, modes = _turn(1.02 * r_min)
    assert abs(dpy) < 1e-6 and modes == {"line-stick"}
    dpy, modes = _turn(0.98 * r_min)
    assert dpy < -1e-4 and "line-slide-" in modes


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_turn_tighter_than_motion_cone_slides_outward(sign: float) -> None:
    dpy, modes = _turn(0.8, sign, seconds=2.0)
    assert sign * dpy < -1e-3  # outward of the turn: right (−y) for a left turn
    assert ("line-slide-" if sign > 0 else "line-slide+") in modes


def test_backing_away_leaves_the_box_exactly_still() -> None:
    sc = make_scenario()
    plant = QuasiStaticPlant()
    pose = np.array([0.4, 0.0, 0.0])
    m = plant.reset(sc, [0, 0, 0], pose)
    for _ in range(20):
        m = plant.step(-0.2, 0.3)
        assert np.array_equal(m.object_pose, pose)
    assert plant.contact.mode == "separated"
    # After a push, once the robot's actual speed is negative the box does not move at all.
    plant.reset(sc, [0, 0, 0], pose)
    for _ in range(15):
        m = plant.step(0.2, 0.0)
    still = None
    for _ in range(30):
        m = plant.step(-0.2, 0.0)
        if still is None and m.robot_velocity[0] < 0.0:
            still = m.object_pose.copy()
        if still is not None:
            assert np.array_equal(m.object_pose, still)
    assert still is not None and still[0] > 0.5


def test_slightly_rotated_box_turns_flush_then_moves_rigidly() -> None:
    sc = make_scenario()
    plant = QuasiStaticPlant()
    plant.reset(sc, [0, 0, 0], corner_pose(0.08, 0.1))
    m = None
    for _ in range(60):
        m = plant.step(0.2, 0.0)
    assert plant.contact.mode == "line-stick"
    rel = relative_pose(m.robot_pose, m.object_pose)
    assert rel[2] == 0.0  # exactly flush
    for _ in range(20):
        m = plant.step(0.2, 0.1)
    np.testing.assert_allclose(relative_pose(m.robot_pose, m.object_pose), rel, atol=1e-12)


def penetration(robot_pose: np.ndarray, object_pose: np.ndarray, size: tuple[float, float],
                b: float, h: float) -> float:
    """How deep the bumper segment is inside the box [m] (≤ 0: apart), by the separating-axis
    theorem: the smallest overlap of the projections on the bumper normal and the box axes."""
    px, py, phi = relative_pose(robot_pose, object_pose)
    e1 = np.array([math.cos(phi), math.sin(phi)])
    e2 = np.array([-math.sin(phi), math.cos(phi)])
    centre = np.array([px, py])
    ha, hc = 0.5 * size[0], 0.5 * size[1]
    corners = np.array([centre + s1 * ha * e1 + s2 * hc * e2 for s1 in (-1, 1) for s2 in (-1, 1)])
    ends = np.array([[b, -h], [b, h]])
    depth = math.inf
    for axis in (np.array([1.0, 0.0]), e1, e2):
        pb, ps = corners @ axis, ends @ axis
        depth = min(depth, pb.max() - ps.min(), ps.max() - pb.min())
    return depth


def _random_run(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    sc = make_scenario({"size": [0.35, 0.25], "mu_pusher": 0.4})
    plant = QuasiStaticPlant()
    m = plant.reset(sc, [0.1, -0.2, 0.4], [0.1 + 0.52 * math.cos(0.55) - 0.05,
                                            -0.2 + 0.52 * math.sin(0.55), 0.6])
    out = []
    cmds = np.column_stack([rng.uniform(-0.1, 0.35, 300), rng.uniform(-1.2, 1.2, 300)])
    for v, w in cmds:
        m = plant.step(v, w)
        assert penetration(m.robot_pose, m.object_pose, (0.35, 0.25), B, H) <= 1e-6
        if relative_pose(m.robot_pose, m.object_pose)[0] > B:  # box ahead of the bumper face
            assert bumper_gap(m.robot_pose, m.object_pose, (0.35, 0.25), B, 2 * H)[0] >= -1e-6
        out.append(np.concatenate([m.robot_pose, m.robot_velocity, m.object_pose]))
    return np.array(out)


def test_deterministic_and_never_penetrates() -> None:
    a = _random_run(7)
    b = _random_run(7)
    assert np.array_equal(a, b)
    assert np.ptp(a[:, 5:7], axis=0).max() > 0.3  # the box was really pushed around


def test_substep_convergence() -> None:
    """The default substep (10 per 0.1 s) against 20× finer on a run with sliding, pivoting,
    a face turning flush and the box sliding off the bumper end."""
    sc = make_scenario()

    def run(max_substep: float) -> np.ndarray:
        plant = QuasiStaticPlant(max_substep=max_substep)
        plant.reset(sc, [0, 0, 0], [0.4, 0.28, 0.0])
        m = None
        for _ in range(60):
            m = plant.step(0.2, 0.1)
        return m.object_pose

    coarse, fine = run(0.01), run(0.0005)
    assert np.hypot(*(coarse[:2] - fine[:2])) < 1e-5
    assert abs(coarse[2] - fine[2]) < 1e-4


def test_contact_state_modes_are_named() -> None:
    assert set(MODE_NAMES) == {"separated", "line-stick", "line-slide+", "line-slide-",
                               "point-stick", "point-slide+", "point-slide-"}
