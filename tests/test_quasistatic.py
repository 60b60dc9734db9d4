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

import pushmpc.plants.quasistatic as qs_package
from pushmpc.geometry import bumper_gap, relative_pose
from pushmpc.interfaces import Plant
from pushmpc.model.limit_surface import GRAVITY, LimitSurface
from pushmpc.model.params import ObjectParams, RobotParams
from pushmpc.plants import create_plant
from pushmpc.plants.quasistatic import MODE_NAMES, QuasiStaticPlant

B = 0.25  # default bumper_offset [m]
H = 0.20  # half the default bumper_width [m]
TS = 0.1  # control period [s]


def make_plant(obj: dict | None = None, robot: dict | None = None, Ts: float = TS,
               **kwargs: object) -> QuasiStaticPlant:
    """A plant with default parameters overridden by ``obj``/``robot``."""
    return QuasiStaticPlant(RobotParams(**(robot or {})), ObjectParams(**(obj or {})), Ts,
                            **kwargs)


def ls_ratio(obj: ObjectParams) -> float:
    """k = (f_max / m_max)²: the twist is parallel to diag(1, 1, k) · w."""
    if obj.pressure == "uniform":
        ls = LimitSurface.rectangle(obj.size[0], obj.size[1], obj.mass, obj.mu_ground)
        return (ls.f_max / ls.m_max) ** 2
    return 1.0 / (0.5 * math.hypot(*obj.size)) ** 2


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


def check_against_reference(plant: QuasiStaticPlant, v: float, w: float,
                            contacts: list) -> str:
    st = plant.instantaneous(v, w)
    centre = st.object_pose[:2]
    refs = reference_twists(v, w, centre, contacts, plant.obj.mu_pusher, ls_ratio(plant.obj))
    assert refs, "reference LCP found no solution"
    scale = max(np.linalg.norm(refs[0]), abs(v) + abs(w))
    for r in refs:  # the twist is unique
        assert np.linalg.norm(r - refs[0]) <= 1e-8 * scale
    np.testing.assert_allclose(st.object_twist, refs[0], atol=1e-9 * scale, rtol=0)
    return st.mode


# ------------------------------------------------------------------ imports and layering
_SRC = Path(qs_package.__file__).resolve().parents[3]  # the directory holding pushmpc/
_FORBIDDEN = ("pushmpc.scenario", "pushmpc.control", "pushmpc.reference")


def _module_file(name: str, root: Path = _SRC) -> Path | None:
    base = root.joinpath(*name.split("."))
    if (base / "__init__.py").is_file():
        return base / "__init__.py"
    if base.with_suffix(".py").is_file():
        return base.with_suffix(".py")
    return None


def _pushmpc_imports(path: Path, module: str, root: Path = _SRC) -> set[str]:
    """The pushmpc modules the file of ``module`` imports (``from a import b``: ``a``, and
    ``a.b`` where that is a module; relative imports resolved; ``TYPE_CHECKING`` ones too)."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".")
                base = ".".join(parts[: len(parts) - node.level + 1])
                target = f"{base}.{node.module}" if node.module else base
            else:
                target = node.module or ""
            found.add(target)
            found.update(f"{target}.{a.name}" for a in node.names
                         if _module_file(f"{target}.{a.name}", root))
    return {n for n in found if n.split(".")[0] == "pushmpc"}


def _closure(start: set[str], root: Path = _SRC) -> set[str]:
    """Every pushmpc module reached from ``start`` through imports, with the parent packages'
    ``__init__`` (except the umbrella ``pushmpc/__init__``, which imports every layer)."""
    seen: set[str] = set()
    todo = list(start)
    while todo:
        name = todo.pop()
        if name in seen or name == "pushmpc":
            continue
        seen.add(name)
        parts = name.split(".")
        todo.extend(".".join(parts[:i]) for i in range(2, len(parts)))
        path = _module_file(name, root)
        if path is not None:
            todo.extend(_pushmpc_imports(path, name, root))
    return seen


def test_import_scanner_finds_indirect_imports(tmp_path: Path) -> None:
    """The scanner the layering test relies on follows imports, parent packages, relative and
    ``TYPE_CHECKING`` imports (a fake ``pushmpc`` tree)."""
    files = {
        "pushmpc/__init__.py": "from pushmpc import reference\n",
        "pushmpc/plant.py": "import numpy\nfrom pushmpc.sub.inner import f\n",
        "pushmpc/sub/__init__.py": "from . import helper\n",
        "pushmpc/sub/helper.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                                 "    from ..control import LTVMPC\n",
        "pushmpc/sub/inner.py": "def f(): ...\n",
        "pushmpc/control.py": "from pushmpc import scenario\n",
        "pushmpc/scenario.py": "",
        "pushmpc/reference.py": "",
    }
    for rel, text in files.items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text(text, encoding="utf-8")
    reached = _closure({"pushmpc.plant"}, tmp_path)
    assert reached == {"pushmpc.plant", "pushmpc.sub", "pushmpc.sub.inner", "pushmpc.sub.helper",
                       "pushmpc.control", "pushmpc.scenario"}


def test_plant_is_independent_of_the_controller_and_the_scenario() -> None:
    """The plant's modules import only the friction law, the parameter types, the measurement
    type and the geometry helpers, and nothing they pull in reaches the controller, the
    reference or the scenario schema."""
    package_dir = Path(qs_package.__file__).parent
    modules = {f"pushmpc.plants.quasistatic.{p.stem}".removesuffix(".__init__")
               for p in package_dir.glob("*.py")}
    assert {"pushmpc.plants.quasistatic.plant", "pushmpc.plants.quasistatic.modes",
            "pushmpc.plants.quasistatic.contact"} <= modules
    direct = set()
    for m in modules:
        path = _module_file(m)
        assert path is not None
        direct |= _pushmpc_imports(path, m)
    outside = {m for m in direct if not m.startswith("pushmpc.plants.quasistatic")}
    assert outside == {"pushmpc.geometry", "pushmpc.interfaces", "pushmpc.model.limit_surface",
                       "pushmpc.model.params"}
    reached = _closure(modules)
    assert "pushmpc.model.robot" in reached  # through pushmpc.geometry: the walk follows imports
    bad = sorted(m for m in reached if m.startswith(_FORBIDDEN))
    assert not bad, f"the quasi-static plant reaches {bad}"


# ------------------------------------------------------------------ construction and API
def test_protocol_registry_and_context_manager() -> None:
    robot, obj = RobotParams(), ObjectParams()
    plant = create_plant("quasistatic", robot, obj, TS, robot_pose=(1.0, 2.0, 0.5))
    assert isinstance(plant, QuasiStaticPlant)
    assert isinstance(plant, Plant)
    assert plant.name == "quasistatic"
    assert plant.Ts == TS and plant.substeps == 10
    m = plant.reset()
    np.testing.assert_allclose(m.robot_pose, [1.0, 2.0, 0.5], rtol=0, atol=1e-15)
    with QuasiStaticPlant(robot, obj, 0.05, max_substep=0.003) as inner:
        assert inner.substeps == 17  # ceil(0.05 / 0.003)
        inner.reset()
        m = inner.step((0.2, 0.0))
        assert m.t == pytest.approx(0.05, abs=1e-15)
    inner.close()  # closing twice is harmless, and the plant still works
    inner.reset()
    plant.close()


@pytest.mark.parametrize(("size", "heading"), [((0.3, 0.3), 0.0), ((0.2, 0.5), 1.9),
                                               ((0.5, 0.1), -2.8)])
def test_default_object_pose_touches_the_bumper_centred(size: tuple[float, float],
                                                        heading: float) -> None:
    """object_pose=None: the box's rear face on the bumper face, centred, same heading."""
    plant = make_plant({"size": size}, robot_pose=(1.0, -2.0, heading))
    m = plant.reset()
    np.testing.assert_allclose(relative_pose(m.robot_pose, m.object_pose),
                               [B + 0.5 * size[0], 0.0, 0.0], atol=1e-12)
    gap, overlap = bumper_gap(m.robot_pose, m.object_pose, size, B, 2 * H)
    assert gap == pytest.approx(0.0, abs=1e-12)
    assert overlap == pytest.approx(min(size[1], 2 * H), abs=1e-12)
    assert m.t == 0.0 and np.array_equal(m.robot_velocity, [0.0, 0.0])
    assert plant.instantaneous(0.2, 0.0).mode == "line-stick"


def test_reset_poses_default_to_construction_and_replay_exactly() -> None:
    r0, o0 = np.array([0.3, -0.1, 0.2]), np.array([0.75, 0.05, 0.35])
    plant = make_plant(robot_pose=r0, object_pose=o0)
    commands = [(0.25, 0.8 * math.sin(0.2 * k)) for k in range(40)]

    # (Headings pass through the (-π, π] wrap, which may round by an ulp: hence atol.)
    def run() -> np.ndarray:
        m = plant.reset()
        assert m.t == 0.0
        np.testing.assert_allclose(m.robot_pose, r0, rtol=0, atol=1e-15)
        np.testing.assert_allclose(m.object_pose, o0, rtol=0, atol=1e-15)
        np.testing.assert_array_equal(m.robot_velocity, [0.0, 0.0])
        return np.array([plant.step(c).object_pose for c in commands])

    first = run()
    assert np.ptp(first, axis=0).max() > 0.1  # the box was pushed
    assert np.array_equal(run(), first)  # a reset restores the state completely
    # Given poses override the construction-time ones (each independently).
    r1, o1 = np.array([5.0, 5.0, -1.0]), np.array([-3.0, 1.0, 0.4])
    m = plant.reset(r1, o1)
    np.testing.assert_allclose(m.robot_pose, r1, rtol=0, atol=1e-15)
    np.testing.assert_allclose(m.object_pose, o1, rtol=0, atol=1e-15)
    m = plant.reset(robot_pose=r1)
    np.testing.assert_allclose(m.object_pose, o0, rtol=0, atol=1e-15)
    m = plant.reset(object_pose=o1)
    np.testing.assert_allclose(m.robot_pose, r0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(m.object_pose, o1, rtol=0, atol=1e-15)


def test_reset_pushes_a_penetrating_box_out_of_the_bumper() -> None:
    """The box's rear face placed 0.05 m behind the bumper face ends up on it: x = b + 0.15."""
    plant = make_plant()
    m = plant.reset((0.0, 0.0, 0.0), (0.35, 0.02, 0.0))
    np.testing.assert_allclose(m.object_pose, [0.4, 0.02, 0.0], atol=1e-12)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"Ts": 0.0}, "Ts"),
    ({"Ts": -0.1}, "Ts"),
    ({"Ts": math.nan}, "Ts"),
    ({"Ts": math.inf}, "Ts"),
    ({"max_substep": 0.0}, "max_substep"),
    ({"max_substep": math.nan}, "max_substep"),
    ({"robot_pose": (0.0, 0.0)}, "robot_pose"),
    ({"robot_pose": [[0.0, 0.0, 0.0]]}, "robot_pose"),
    ({"robot_pose": (0.0, 0.0, math.nan)}, "robot_pose"),
    ({"object_pose": (0.4, 0.0, 0.0, 0.0)}, "object_pose"),
    ({"object_pose": (math.inf, 0.0, 0.0)}, "object_pose"),
    ({"robot": {"max_accel": 0.0}}, "max_accel"),
    ({"robot": {"bumper_width": -0.4}}, "bumper_width"),
    ({"robot": {"max_turn_rate": math.nan}}, "max_turn_rate"),
    ({"robot": {"bumper_offset": math.inf}}, "bumper_offset"),
    ({"obj": {"size": (0.3, 0.0)}}, "size"),
    ({"obj": {"size": (0.3,)}}, "size"),
    ({"obj": {"mass": -1.0}}, "mass"),
    ({"obj": {"mu_ground": 0.0}}, "mu_ground"),
    ({"obj": {"mu_pusher": -0.1}}, "mu_pusher"),
    ({"obj": {"pressure": "bogus"}}, "pressure"),
])
def test_constructor_rejects_bad_arguments(kwargs: dict, match: str) -> None:
    kwargs = dict(kwargs)
    robot = RobotParams(**kwargs.pop("robot", {}))
    obj = ObjectParams(**kwargs.pop("obj", {}))
    Ts = kwargs.pop("Ts", TS)
    with pytest.raises(ValueError, match=match):
        QuasiStaticPlant(robot, obj, Ts, **kwargs)


def test_reset_and_step_reject_bad_arguments() -> None:
    plant = make_plant()
    with pytest.raises(RuntimeError, match="reset"):
        plant.step((0.1, 0.0))
    with pytest.raises(RuntimeError, match="reset"):
        plant.instantaneous(0.1, 0.0)
    with pytest.raises(ValueError, match="robot_pose"):
        plant.reset(robot_pose=(0.0, 0.0))
    with pytest.raises(ValueError, match="object_pose"):
        plant.reset(object_pose=(0.0, math.nan, 0.0))
    plant.reset()
    for bad in [(math.nan, 0.0), (0.1, math.inf), 0.2, (0.1, 0.0, 0.0), ("fast", 0.0)]:
        with pytest.raises(ValueError, match="command"):
            plant.step(bad)  # type: ignore[arg-type]


def test_limit_surface_from_the_object_parameters() -> None:
    """Uniform square of side a: m_max/f_max = a (√2 + ln(1 + √2))/6, the mean distance of its
    points from the centre; corner support: every support point at the half-diagonal."""
    plant = make_plant({"size": (0.4, 0.4), "mass": 3.0, "mu_ground": 0.6})
    f = 0.6 * 3.0 * GRAVITY
    assert plant.limit_surface.f_max == pytest.approx(f, rel=1e-15)
    assert plant.limit_surface.m_max == pytest.approx(
        f * 0.4 * (math.sqrt(2.0) + math.log(1.0 + math.sqrt(2.0))) / 6.0, rel=1e-12)
    plant = make_plant({"size": (0.3, 0.4), "mass": 3.0, "mu_ground": 0.6,
                        "pressure": "corners"})
    assert plant.limit_surface.m_max == pytest.approx(f * 0.25, rel=1e-12)


# ------------------------------------------------------------------------------ physics
@pytest.mark.parametrize("heading", [0.0, 0.7, -2.5])
def test_centred_straight_push_is_rigid(heading: float) -> None:
    c, s = math.cos(heading), math.sin(heading)
    r0 = np.array([0.0, 0.0, heading])
    o0 = np.array([0.4 * c, 0.4 * s, heading])
    plant = make_plant(robot_pose=r0, object_pose=o0)
    m = plant.reset()
    rel0 = relative_pose(m.robot_pose, m.object_pose)
    for _ in range(300):
        m = plant.step((0.2, 0.0))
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
    plant = make_plant()
    plant.reset([0, 0, 0], [3.0, 0, 0])
    m = plant.step((0.2, 1.0))
    assert m.robot_velocity[0] == pytest.approx(0.3 * 0.1, abs=1e-15)
    assert m.robot_velocity[1] == pytest.approx(math.radians(100.0) * 0.1, abs=1e-15)
    assert m.robot_pose[2] == pytest.approx(0.5 * math.radians(100.0) * 0.1**2, abs=1e-15)
    for _ in range(100):
        m = plant.step((50.0, -50.0))  # clamped to max_speed, max_turn_rate
    assert m.robot_velocity[0] == pytest.approx(1.2, abs=1e-15)
    assert m.robot_velocity[1] == pytest.approx(-math.radians(300.0), abs=1e-15)


@pytest.mark.parametrize("vc", [0.2, -0.2, 0.01, -0.004])
def test_straight_ramp_distance(vc: float) -> None:
    """From rest, one 0.1 s period straight at command vc, a = 0.3 m/s²: the speed ramps to
    min(|vc|, 0.03) and the distance is that of the trapezoid, 0.5 a t² while ramping, then
    vc (T − |vc|/a) + vc |vc| / (2 a)."""
    plant = make_plant()
    plant.reset([0, 0, 0], [3.0, 0, 0])
    m = plant.step((vc, 0.0))
    a, T = 0.3, 0.1
    if abs(vc) >= a * T:
        dist = math.copysign(0.5 * a * T * T, vc)
        speed = math.copysign(a * T, vc)
    else:
        dist = vc * (T - abs(vc) / a) + vc * abs(vc) / (2 * a)
        speed = vc
    assert m.robot_pose[0] == pytest.approx(dist, abs=1e-15)
    assert m.robot_velocity[0] == pytest.approx(speed, abs=1e-15)
    assert m.robot_pose[1] == 0.0 and m.robot_pose[2] == 0.0


CORNERS = [(0.3, 0.05), (-0.3, -0.05), (-0.25, 0.12)]


@pytest.mark.parametrize(("phi", "c"), CORNERS)
def test_corner_push_sticking_matches_closed_form(phi: float, c: float) -> None:
    """A box corner pushed by the bumper at lateral offset c, sticking.

    Contact force f = (f_x, f_y) at r = corner − centre, wrench w = (f_x, f_y, r_x f_y − r_y f_x),
    twist V = H' w with H' = diag(1, 1, k), k = (f_max/m_max)². Sticking: the corner moves with
    the bumper, (V_x − V_θ r_y, V_y + V_θ r_x) = (v, 0). Solving by hand,
    f ∝ (1 + k r_x², k r_x r_y) and V ∝ (1 + k r_x², k r_x r_y, −k r_y).
    """
    plant = make_plant({"mu_pusher": 0.8})
    k = ls_ratio(plant.obj)
    pose = corner_pose(phi, c)
    plant.reset([0, 0, 0], pose)
    corner = np.array([B, c])
    rx, ry = corner - pose[:2]
    f = np.array([1 + k * rx * rx, k * rx * ry])
    assert abs(f[1]) <= 0.8 * f[0]  # inside the friction cone: it sticks
    expected = np.array([1 + k * rx * rx, k * rx * ry, -k * ry])
    assert np.sign(expected[2]) == -np.sign(ry)  # turns away from the side of the corner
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
    fast = make_plant({"mu_pusher": 0.8}, Ts=0.001)
    fast.reset([0, 0, 0], pose)
    m = fast.step((0.2, 0.0))
    dpose = m.object_pose - pose
    np.testing.assert_allclose(unit(dpose), unit(expected), rtol=0, atol=2e-6)


@pytest.mark.parametrize(("phi", "c"), CORNERS)
def test_corner_push_sliding_is_on_the_cone_edge(phi: float, c: float) -> None:
    """Same corner push with μ = 0.1: the force leaves the cone, so the corner slides with the
    force on the cone edge opposing the slip, and the normal velocity still matches. The
    sticking force's tangential part k r_x r_y is what friction cannot supply, so the corner
    slips the other way: towards +y (the robot's left) when r_x r_y < 0."""
    plant = make_plant({"mu_pusher": 0.1})
    k = ls_ratio(plant.obj)
    pose = corner_pose(phi, c)
    plant.reset([0, 0, 0], pose)
    rx, ry = np.array([B, c]) - pose[:2]
    assert abs(k * rx * ry) > 0.1 * (1 + k * rx * rx)  # sticking force outside the cone
    st = plant.instantaneous(0.2, 0.0)
    assert st.mode == ("point-slide+" if rx * ry < 0 else "point-slide-")
    assert np.sign(st.slip) == -np.sign(rx * ry)
    (fx, fy), = st.forces
    assert abs(fy) == pytest.approx(0.1 * fx, rel=1e-12)
    assert np.sign(fy) == -np.sign(st.slip)  # friction opposes the slip
    Vx, Vy, Vt = st.object_twist
    assert Vx - Vt * ry == pytest.approx(0.2, abs=1e-12)  # no penetration, no separation
    assert Vy + Vt * rx == pytest.approx(st.slip, abs=1e-12)
    w = np.array([fx, fy, rx * fy - ry * fx])
    np.testing.assert_allclose(unit(st.object_twist), unit(np.diag([1, 1, k]) @ w), atol=1e-12)


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_overhanging_box_pivots_on_the_bumper_end(side: float) -> None:
    """Box centre beyond the bumper end (|p_y| = 0.28 > h): the line contact cannot hold the
    torque, the box pivots on the bumper end (b, ±h) and turns towards the robot's side."""
    plant = make_plant({"mu_pusher": 0.8})
    k = ls_ratio(plant.obj)
    pose = np.array([0.4, side * 0.28, 0.0])
    plant.reset([0, 0, 0], pose)
    st = plant.instantaneous(0.2, 0.0)
    assert st.mode == "point-stick"
    np.testing.assert_allclose(st.points, [[B, side * H]], atol=1e-15)
    rx, ry = B - 0.4, side * (H - 0.28)
    expected = np.array([1 + k * rx * rx, k * rx * ry, -k * ry])
    np.testing.assert_allclose(unit(st.object_twist), unit(expected), atol=1e-12)
    assert side * st.object_twist[2] > 0
    m = None
    for _ in range(10):
        m = plant.step((0.2, 0.0))
    assert side * m.object_pose[2] > 0.05  # it rotated (towards the robot's side) by > 3°


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_offset_box_with_centre_inside_overlap_translates(side: float) -> None:
    """Aligned box offset by 0.1 m: its centre is within the contact overlap, so the normal
    force can act through it and the box translates with the robot without turning (line
    contact sticks). After 5 s at 0.2 m/s (ramp at 0.3 m/s²) both moved 1 − 0.04/0.6 m."""
    plant = make_plant()
    plant.reset([0, 0, 0], [0.4, side * 0.1, 0.0])
    st = plant.instantaneous(0.2, 0.0)
    assert st.mode == "line-stick"
    overlap = [[B, -0.05], [B, H]] if side > 0 else [[B, -H], [B, 0.05]]
    np.testing.assert_allclose(st.points, overlap, atol=1e-15)
    m = None
    for _ in range(50):
        m = plant.step((0.2, 0.0))
    assert m.object_pose[1] == side * 0.1 and m.object_pose[2] == 0.0
    assert m.robot_pose[0] == pytest.approx(1.0 - 0.04 / 0.6, abs=1e-12)
    assert m.object_pose[0] == pytest.approx(0.4 + 1.0 - 0.04 / 0.6, abs=1e-12)


# Each mode from a configuration whose outcome follows by hand (see the tests above):
# backing away separates; a centred push sticks; turning at |ω/v| = 1.25 > μ/p_x = 0.75 slides
# the box outward of the turn; a corner push sticks at μ = 0.8 and slips towards the side
# where r_x r_y < 0 at μ = 0.1.
MODE_CASES = [
    ("separated", {}, [0.4, 0.0, 0.0], (-0.2, 0.3)),
    ("line-stick", {}, [0.4, 0.0, 0.0], (0.2, 0.0)),
    ("line-slide-", {}, [0.4, 0.0, 0.0], (0.2, 0.25)),
    ("line-slide+", {}, [0.4, 0.0, 0.0], (0.2, -0.25)),
    ("point-stick", {"mu_pusher": 0.8}, corner_pose(0.3, 0.05), (0.2, 0.0)),
    ("point-slide+", {"mu_pusher": 0.1}, corner_pose(0.3, 0.05), (0.2, 0.0)),
    ("point-slide-", {"mu_pusher": 0.1}, corner_pose(-0.3, -0.05), (0.2, 0.0)),
]


@pytest.mark.parametrize(("mode", "obj", "pose", "command"), MODE_CASES)
def test_contact_modes_are_named_by_the_physics(mode: str, obj: dict, pose: list,
                                                command: tuple[float, float]) -> None:
    """The reported mode and its slip sign (+: the box slips towards the robot's left)."""
    plant = make_plant(obj)
    plant.reset([0, 0, 0], pose)
    st = plant.instantaneous(*command)
    assert st.mode == mode
    if mode == "separated":
        assert len(st.points) == 0 and not st.wrench.any() and not st.object_twist.any()
        return
    assert len(st.points) == (2 if mode.startswith("line") else 1)
    if mode.endswith("stick"):
        assert st.slip == 0.0
    else:
        assert np.sign(st.slip) == (1.0 if mode.endswith("+") else -1.0)
        # The box centre's lateral velocity relative to the bumper has the slip's sign.
        rel_vy = st.object_twist[1] - command[1] * st.object_pose[0]
        if mode.startswith("line"):
            assert rel_vy == pytest.approx(st.slip, abs=1e-12)


def test_mode_cases_cover_every_mode() -> None:
    assert sorted(c[0] for c in MODE_CASES) == sorted(MODE_NAMES)


def test_modes_match_independent_lcp() -> None:
    """Random aligned, corner and bumper-end configurations (both sides) and robot twists
    (120 × 4): the plant's object twist equals the unique solution of the enumerated LCP."""
    rng = np.random.default_rng(2024)
    seen = set()
    for trial in range(120):
        mu = float(rng.choice([0.0, 0.15, 0.3, 0.6, 1.0]))
        pressure = "corners" if trial % 3 == 0 else "uniform"
        size = (float(rng.uniform(0.15, 0.6)), float(rng.uniform(0.15, 0.6)))
        plant = make_plant({"mu_pusher": mu, "pressure": pressure, "size": size})
        ha, hc = 0.5 * size[0], 0.5 * size[1]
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
        else:  # rotated: the bumper end (b, ±h) on the rear face
            side = float(rng.choice([-1, 1]))
            phi = side * float(rng.uniform(0.05, 0.7))
            tau = float(rng.uniform(-hc + 0.01, hc - 0.01))
            e1 = np.array([math.cos(phi), math.sin(phi)])
            e2 = np.array([-math.sin(phi), math.cos(phi)])
            end = np.array([B, side * H])
            centre = end + ha * e1 - tau * e2
            pose = np.array([centre[0], centre[1], phi])
            contacts = [(tuple(end), tuple(e1))]
        plant.reset([0, 0, 0], pose)
        st = plant.instantaneous(1.0, 0.0)
        np.testing.assert_allclose(st.candidates, [q for q, _ in contacts], atol=1e-12)
        np.testing.assert_allclose(st.normals[0], contacts[0][1], atol=1e-12)
        for _ in range(4):
            v = float(rng.uniform(-0.1, 0.4))
            w = float(rng.uniform(-1.5, 1.5))
            seen.add(check_against_reference(plant, v, w, contacts))
    assert set(MODE_NAMES) == seen  # every mode was exercised against the oracle


def _turn(radius: float, sign: float = 1.0, seconds: float = 3.0) -> tuple[float, set]:
    """Centred 0.3 m box, b = 0.25 (p_x = 0.4), μ = 0.3: ramp up straight, then turn at
    ω = ±v/R. Returns the change of the box's lateral position in the robot frame."""
    plant = make_plant({"mu_pusher": 0.3})
    plant.reset([0, 0, 0], [0.4, 0.0, 0.0])
    m = None
    for _ in range(10):
        m = plant.step((0.2, 0.0))
    py0 = relative_pose(m.robot_pose, m.object_pose)[1]
    modes = set()
    for _ in range(round(seconds / 0.1)):
        m = plant.step((0.2, sign * 0.2 / radius))
        modes.add(plant.contact.mode)
    return relative_pose(m.robot_pose, m.object_pose)[1] - py0, modes


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_turn_inside_motion_cone_sticks(sign: float) -> None:
    dpy, modes = _turn(2.0, sign)
    assert abs(dpy) < 1e-6
    assert modes == {"line-stick"}
    r_min = 0.4 / 0.3  # sticking limit |ω/v| <= μ / p_x (DESIGN §2)
    dpy, modes = _turn(1.02 * r_min, sign)
    assert abs(dpy) < 1e-6 and modes == {"line-stick"}
    dpy, modes = _turn(0.98 * r_min, sign)
    assert sign * dpy < -1e-4 and ("line-slide-" if sign > 0 else "line-slide+") in modes


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_turn_tighter_than_motion_cone_slides_outward(sign: float) -> None:
    dpy, modes = _turn(0.8, sign, seconds=2.0)
    assert sign * dpy < -1e-3  # outward of the turn: right (−y) for a left turn
    assert ("line-slide-" if sign > 0 else "line-slide+") in modes


def test_backing_away_leaves_the_box_exactly_still() -> None:
    plant = make_plant()
    pose = np.array([0.4, 0.0, 0.0])
    m = plant.reset([0, 0, 0], pose)
    for _ in range(20):
        m = plant.step((-0.2, 0.3))
        assert np.array_equal(m.object_pose, pose)
    assert plant.contact.mode == "separated"
    # After a push, once the robot's actual speed is negative the box does not move at all.
    plant.reset([0, 0, 0], pose)
    for _ in range(15):
        m = plant.step((0.2, 0.0))
    still = None
    for _ in range(30):
        m = plant.step((-0.2, 0.0))
        if still is None and m.robot_velocity[0] < 0.0:
            still = m.object_pose.copy()
        if still is not None:
            assert np.array_equal(m.object_pose, still)
    assert still is not None and still[0] > 0.5


@pytest.mark.parametrize("heading", [0.0, 2.2])
def test_box_at_a_small_gap_stays_put_until_the_bumper_reaches_it(heading: float) -> None:
    """A box 0.1 mm ahead of the bumper is not in contact: the robot closing half of that gap
    leaves it exactly where it is (a contact tolerance of even 0.1 mm would push it); once the
    bumper has crossed the gap the box moves by the robot's advance minus the gap."""
    gap0 = 1e-4
    c, s = math.cos(heading), math.sin(heading)
    d = B + 0.15 + gap0
    box = np.array([d * c, d * s, heading])
    plant = make_plant()
    m = plant.reset([0.0, 0.0, heading], box)
    assert bumper_gap(m.robot_pose, m.object_pose, (0.3, 0.3), B, 2 * H)[0] == \
        pytest.approx(gap0, abs=1e-15)
    # From rest at 0.3 m/s² to 0.5 mm/s: the robot advances 0.1 s · 0.5 mm/s − (0.5 mm/s)²/0.6
    # ≈ 0.0496 mm per period, half the gap.
    for k in (1, 2):
        m = plant.step((5e-4, 0.0))
        assert np.array_equal(m.object_pose, box)
        assert plant.contact.mode == "separated"
        advance = float(np.hypot(*m.robot_pose[:2]))
        assert advance == pytest.approx(k * 5e-5 - 5e-4**2 / 0.6, rel=1e-9)
        assert advance < gap0
        assert bumper_gap(m.robot_pose, m.object_pose, (0.3, 0.3), B, 2 * H)[0] == \
            pytest.approx(gap0 - advance, abs=1e-12)
    for _ in range(10):
        m = plant.step((0.1, 0.0))
    assert plant.contact.mode == "line-stick"
    moved = float(np.hypot(*(m.object_pose[:2] - box[:2])))
    assert moved == pytest.approx(float(np.hypot(*m.robot_pose[:2])) - gap0, abs=1e-12)
    assert moved > 0.05
    np.testing.assert_allclose(m.object_pose[2], heading, atol=1e-12)


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_slightly_rotated_box_turns_flush_then_moves_rigidly(side: float) -> None:
    plant = make_plant()
    plant.reset([0, 0, 0], corner_pose(side * 0.08, side * 0.1))
    m = None
    for _ in range(60):
        m = plant.step((0.2, 0.0))
    assert plant.contact.mode == "line-stick"
    rel = relative_pose(m.robot_pose, m.object_pose)
    assert rel[2] == 0.0  # exactly flush
    for _ in range(20):
        m = plant.step((0.2, side * 0.1))
    np.testing.assert_allclose(relative_pose(m.robot_pose, m.object_pose), rel, atol=1e-12)


def to_robot(points: np.ndarray, robot_pose: np.ndarray) -> np.ndarray:
    """World points (n, 2) in the robot frame."""
    c, s = math.cos(robot_pose[2]), math.sin(robot_pose[2])
    return (np.asarray(points) - robot_pose[:2]) @ np.array([[c, -s], [s, c]])


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_corner_reaching_the_bumper_end_continues_on_the_rear_face(side: float) -> None:
    """A rotated box's rear corner slides along the bumper (μ = 0.05) until it reaches the
    bumper end (b, ±h). The contact continues there as the bumper end on the box's rear face:
    the force acts along that face's normal e1 = (cos ψ, sin ψ) (forward, not sideways), the
    box keeps turning until the face is flush and then rides the bumper rigidly, overhanging
    its end."""
    plant = make_plant({"mu_pusher": 0.05})
    plant.reset([0, 0, 0], corner_pose(side * 0.4, side * 0.15))
    at_end = 0
    m = None
    for _ in range(25):
        m = plant.step((0.2, 0.0))
        st = plant.contact  # solved at an instant inside the last substep: use its poses
        pts = to_robot(st.points, st.robot_pose)
        if st.mode.startswith("point") and abs(pts[0, 1]) == pytest.approx(H, abs=1e-12):
            at_end += 1
            assert pts[0, 1] == pytest.approx(side * H, abs=1e-12)
            assert pts[0, 0] == pytest.approx(B, abs=1e-12)
            psi = relative_pose(st.robot_pose, st.object_pose)[2]
            assert side * psi > 0.0  # still turning towards flush
            normal = to_robot(st.normals + st.robot_pose[:2], st.robot_pose)[0]
            np.testing.assert_allclose(normal, [math.cos(psi), math.sin(psi)], atol=1e-9)
            assert penetration(m.robot_pose, m.object_pose, (0.3, 0.3), B, H) <= 1e-9
    assert at_end >= 1
    assert plant.contact.mode == "line-stick"
    rel = relative_pose(m.robot_pose, m.object_pose)
    assert rel[2] == 0.0 and rel[0] == pytest.approx(B + 0.15, abs=1e-12)
    pts = to_robot(plant.contact.points, plant.contact.robot_pose)
    np.testing.assert_allclose(pts[:, 1], sorted([side * H, rel[1] - side * 0.15]), atol=1e-12)
    # The event is located inside its substep: the default substep agrees with 20× finer ones
    # (1e-4 m off when the corner is let run past the bumper end for the rest of the substep).
    fine = make_plant({"mu_pusher": 0.05}, max_substep=0.0005)
    fine.reset([0, 0, 0], corner_pose(side * 0.4, side * 0.15))
    for _ in range(25):
        m_fine = fine.step((0.2, 0.0))
    assert np.hypot(*(m.object_pose[:2] - m_fine.object_pose[:2])) < 1e-5


MIRROR = np.diag([1.0, -1.0, -1.0])
"""Reflection y -> -y of a pose (x, y, θ) -> (x, -y, -θ)."""


@pytest.mark.parametrize(("obj", "pose"), [
    ({"mu_pusher": 0.8}, corner_pose(0.3, 0.05)),
    ({"mu_pusher": 0.1}, corner_pose(0.08, 0.1)),
    ({"mu_pusher": 0.5}, [0.4, 0.28, 0.0]),
    ({"mu_pusher": 0.3, "size": (0.4, 0.25)}, [0.45, 0.07, 0.0]),
    ({"mu_pusher": 0.6, "pressure": "corners"}, [0.4, 0.22, 0.45]),
])
def test_mirror_symmetry(obj: dict, pose: list) -> None:
    """The world mirrored in the robot's x axis: the mirrored start pose driven with (v, −ω)
    gives the mirrored trajectory, with slide+ and slide− swapped (an oracle for the sign
    conventions of every branch: left/right bumper end, corner side, slip direction)."""
    rng = np.random.default_rng(11)
    cmds = np.column_stack([rng.uniform(-0.05, 0.35, 120), rng.uniform(-0.8, 0.8, 120)])
    swap = {"line-slide+": "line-slide-", "line-slide-": "line-slide+",
            "point-slide+": "point-slide-", "point-slide-": "point-slide+"}
    a, b = make_plant(obj), make_plant(obj)
    a.reset([0, 0, 0], pose)
    b.reset([0, 0, 0], MIRROR @ np.asarray(pose, float))
    modes = set()
    for v, w in cmds:
        ma, mb = a.step((v, w)), b.step((v, -w))
        np.testing.assert_allclose(mb.robot_pose, MIRROR @ ma.robot_pose, rtol=0, atol=1e-12)
        np.testing.assert_allclose(mb.object_pose, MIRROR @ ma.object_pose, rtol=0, atol=1e-9)
        assert b.contact.mode == swap.get(a.contact.mode, a.contact.mode)
        modes.add(a.contact.mode)
    assert modes - {"separated"}  # the box was pushed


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
    plant = make_plant({"size": (0.35, 0.25), "mu_pusher": 0.4})
    m = plant.reset([0.1, -0.2, 0.4], [0.1 + 0.52 * math.cos(0.55) - 0.05,
                                       -0.2 + 0.52 * math.sin(0.55), 0.6])
    out = []
    cmds = np.column_stack([rng.uniform(-0.1, 0.35, 300), rng.uniform(-1.2, 1.2, 300)])
    for v, w in cmds:
        m = plant.step((v, w))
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

    def run(max_substep: float) -> np.ndarray:
        plant = make_plant(max_substep=max_substep)
        plant.reset([0, 0, 0], [0.4, 0.28, 0.0])
        m = None
        for _ in range(60):
            m = plant.step((0.2, 0.1))
        return m.object_pose

    coarse, fine = run(0.01), run(0.0005)
    assert np.hypot(*(coarse[:2] - fine[:2])) < 1e-5
    assert abs(coarse[2] - fine[2]) < 1e-4
