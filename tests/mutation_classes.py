"""The bug classes of issue 14, each applied alone to a copy of ``src/`` and run against the
test named to catch it: every one must fail (``make mutation`` runs this after mutmut).

mutmut mutates operators and literals inside functions; these are the semantic single-line bugs
a reviewer fears (a term dropped, a sign or side swapped, a tolerance loosened, a cleanup
forgotten), several of them outside mutmut's reach (module constants, the CLI, the planner).
Usage: ``python tests/mutation_classes.py`` from the repository root; exit 0 when every class
is killed.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class BugClass:
    name: str
    file: str
    old: str
    new: str
    tests: tuple[str, ...]
    count: int = 1
    """How many occurrences of ``old`` are replaced (all of them must exist)."""


MPC = "pushmpc/control/mpc.py"
CTRL = "tests/test_controller.py::"
CLASSES = (
    BugClass("pushing constraint: the p_y term dropped", MPC,
             "Me = np.array([[1.0, -py]", "Me = np.array([[1.0, 0.0]",
             (CTRL + "test_the_plan_moves_an_off_centre_package_rigidly_at_every_stage",)),
    BugClass("pushing constraint: the p_x row's sign flipped", MPC,
             "W[1] - px * W[2]", "W[1] + px * W[2]",
             (CTRL + "test_the_plan_moves_an_off_centre_package_rigidly_at_every_stage",)),
    BugClass("upper rate bounds of a and ε swapped", MPC,
             "self._rate_hi[self._r_rate] = du", "self._rate_hi[self._r_rate] = du[::-1]",
             (CTRL + "test_input_and_rate_bounds_are_respected_and_reached_in_both_signs",)),
    BugClass("ε clamped by a_max", MPC,
             "eps = min(max(eps, -eps_max), eps_max)", "eps = min(max(eps, -a_max), a_max)",
             (CTRL + "test_input_and_rate_bounds_are_respected_and_reached_in_both_signs",)),
    BugClass("Δu-cost linear term: sign on the previous input", MPC,
             "q[self._iu[0]] = -2.0 * (self._Rdu @ self._u_prev)",
             "q[self._iu[0]] = 2.0 * (self._Rdu @ self._u_prev)",
             ("tests/test_qp.py::test_the_rate_cost_pulls_towards_the_last_applied_input",)),
    BugClass("Clarabel backend: inequality sign", "pushmpc/control/solvers.py",
             "self.b[me + mi:me + 2 * mi] = -l_in", "self.b[me + mi:me + 2 * mi] = l_in",
             ("tests/test_qp.py::test_the_controller_solves_the_same_qp_as_the_dense_oracle",)),
    BugClass("quasi-static gap tolerance 1 mm instead of 1e-9 m",
             "pushmpc/plants/quasistatic/contact.py", "GAP_TOL = 1e-9", "GAP_TOL = 1e-3",
             ("tests/test_quasistatic.py::"
              "test_box_at_a_small_gap_stays_put_until_the_bumper_reaches_it",)),
    BugClass("right-turn arcs end at +90° instead of −90°", "pushmpc/planning/pushes.py",
             "quarter = turn * 90.0", "quarter = abs(turn) * 90.0",
             ("tests/test_planning.py::test_right_turn_plan_arcs_turn_minus_90_and_reach_the_goal",)),
    BugClass("object_offset applied to the wrong side", "pushmpc/simulation.py",
             "pose_ahead(robot, d, sc.task.object_offset)",
             "pose_ahead(robot, d, -sc.task.object_offset)",
             ("tests/test_closed_loop.py::test_object_offset_puts_the_package_on_the_named_side",)),
    BugClass("lateral slip measured from 0 instead of the start",
             "pushmpc/experiments/metrics.py", "np.abs(py - py[0]).max()", "np.abs(py).max()",
             ("tests/test_closed_loop.py::test_lateral_slip_is_measured_from_the_start",
              "tests/test_metrics.py::test_lateral_slip_is_the_largest_change_from_the_first_row")),
    BugClass("repositioning circle radius from the box's side instead of its diagonal",
             "pushmpc/planning/repositioning.py", "0.5 * math.hypot(*size)", "0.5 * max(size)",
             ("tests/test_planning.py::"
              "test_repositioning_circle_radius_is_circumradius_plus_bounding_radius",)),
    BugClass("a failing run's temporary output folder left behind", "pushmpc/outfolder.py",
             "                shutil.rmtree(self.tmp, ignore_errors=True)\n", "",
             ("tests/test_cli.py::test_a_run_failing_midway_leaves_no_output_folder",)),
    BugClass("Algorithm 1's one-step command delay lost", MPC,
             "command=command, next_command=", "command=(self._v_cmd, self._w_cmd), next_command=",
             ("tests/test_closed_loop.py::test_algorithm1_one_step_command_delay",)),
    BugClass("MuJoCo Ts not a multiple of mujoco.timestep accepted at load",
             "pushmpc/scenario.py",
             "if round(ratio) < 1 or abs(round(ratio) - ratio) > 1e-6 * ratio:",
             "if False:",
             ("tests/test_scenario.py::"
              "test_mujoco_control_period_must_be_a_multiple_of_the_timestep",)),
)

RIC, KER = "pushmpc/control/riccati.py", "pushmpc/control/kernels.py"
RICCATI_TESTS = ("tests/test_riccati.py",)
#: The default solver's numba kernels, which mutmut cannot mutate (it leaves decorated functions
#: alone): single-line bugs in the Riccati interior point and the compiled linearization, each
#: run against the riccati tests (riccati against PIQP and the exact QP, the kernel against the
#: NumPy path). Each costs a fresh numba compilation (≈ 15–20 s). Not listed: the signs of the
#: pushing slacks (``Kp[·, 4:8]``) — riccati has not been seen to converge with an active slack
#: (those steps go to its PIQP fallback), and an inactive slack's sign changes nothing.
NUMBA_CLASSES = (
    BugClass("riccati: pushing constraint's p_y sign", RIC, "Me[0, 1] = -py", "Me[0, 1] = py",
             RICCATI_TESTS),
    BugClass("riccati: terminal weight replaced by the stage weight", RIC,
             "P[j, j] = 2.0 * Pd[j]", "P[j, j] = 2.0 * Qd[j]", RICCATI_TESTS),
    BugClass("riccati: Δu coupling sign in the recursion", RIC,
             "X[r, 5 + r] = -(2.0 * Rdu[r] + Sr[i, r])", "X[r, 5 + r] = (2.0 * Rdu[r] + Sr[i, r])",
             RICCATI_TESTS),
    BugClass("riccati: 2×2 inverse's off-diagonal sign", RIC,
             "Hi[0, 1] = Hi[1, 0] = -h01 / det", "Hi[0, 1] = Hi[1, 0] = h01 / det", RICCATI_TESTS),
    BugClass("riccati: force weight dropped from the elimination", RIC,
             "d = Sy[i, j] + (2.0 * Rf[j] if j < 4 else 0.0)", "d = Sy[i, j]", RICCATI_TESTS),
    BugClass("riccati: step length ignores the duals", RIC,
             "        if dl.flat[j] < 0.0:\n", "        if dl.flat[j] > 0.0:\n", RICCATI_TESTS),
    BugClass("kernel: Jacobian ∂ė_x/∂e_θ sign", KER, "Mi[0, 2] = -s * sp * Ts",
             "Mi[0, 2] = s * sp * Ts", RICCATI_TESTS),
    BugClass("kernel: Jacobian ∂ė_y/∂e_x sign", KER, "Mi[1, 0] = -wd * Ts", "Mi[1, 0] = wd * Ts",
             RICCATI_TESTS),
    BugClass("kernel: one squaring too few in the ZOH exponential", KER,
             "for _ in range(sq):", "for _ in range(sq - 1):", RICCATI_TESTS),
    BugClass("kernel: RK4's midpoint reference taken at the step's start", KER,
             "v0, v1, v2 = V[2 * i], V[2 * i + 1], V[2 * i + 2]",
             "v0, v1, v2 = V[2 * i], V[2 * i], V[2 * i + 2]", RICCATI_TESTS),
)


def apply(cls: BugClass, src: Path) -> None:
    path = src / cls.file
    text = path.read_text(encoding="utf-8")
    found = text.count(cls.old)
    if found != cls.count:
        raise SystemExit(f"{cls.name}: expected {cls.count} occurrence(s) of {cls.old!r} in "
                         f"{cls.file}, found {found} (update tests/mutation_classes.py)")
    path.write_text(text.replace(cls.old, cls.new), encoding="utf-8")


def run_class(cls: BugClass, work: Path) -> tuple[bool, float]:
    """Apply the bug to a fresh copy of src/ and run its tests: (killed, seconds)."""
    src = work / "src"
    if src.exists():
        shutil.rmtree(src)
    shutil.copytree(ROOT / "src", src, ignore=shutil.ignore_patterns("__pycache__"))
    apply(cls, src)
    env = dict(os.environ, PYTHONPATH=str(src), OPENBLAS_NUM_THREADS="1",
               MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider",
                        *cls.tests], cwd=ROOT, env=env, capture_output=True, text=True)
    if r.returncode not in (0, 1):
        raise SystemExit(f"{cls.name}: pytest exited {r.returncode}\n{r.stdout}\n{r.stderr}")
    return r.returncode == 1, time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    groups = [("bug classes of issue 14", CLASSES), ("numba kernel bugs", NUMBA_CLASSES)]
    if args == ["--numba"]:
        groups = groups[1:]
    elif args:
        raise SystemExit("usage: python tests/mutation_classes.py [--numba]")
    survived = []
    with tempfile.TemporaryDirectory(prefix="pushmpc-classes-") as tmp:
        for title, classes in groups:
            lost = 0
            for cls in classes:
                killed, dt = run_class(cls, Path(tmp))
                print(f"{'killed  ' if killed else 'SURVIVED'} {dt:5.1f} s  {cls.name}  "
                      f"<- {', '.join(t.split('::')[-1] for t in cls.tests)}", flush=True)
                if not killed:
                    survived.append(cls.name)
                    lost += 1
            print(f"{len(classes) - lost} of {len(classes)} {title} killed", flush=True)
    return 1 if survived else 0


if __name__ == "__main__":
    sys.exit(main())
