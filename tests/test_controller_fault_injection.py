"""The controller's ``fault_injector``: a step whose injector answers True reports its solve as
failed with the status text "injected_failure", keeps the iteration count of the solve that did
run, and falls back exactly as for a real failure (the shifted plan, or braking without one);
the steps it leaves alone are the uninjected controller's."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushmpc.control.mpc import LTVMPC
from pushmpc.control.settings import MPCSettings
from pushmpc.interfaces import Measurement, Status
from pushmpc.model import LimitSurface
from test_controller import LINE, OBJ, ROBOT, T_LINE, V_NOM, displaced, path


def _controller(solver: str, fault_injector=None) -> LTVMPC:
    ls = LimitSurface.for_support(*OBJ.size, OBJ.mass, OBJ.mu_ground, OBJ.pressure)
    settings = MPCSettings(solver=solver, object_feedback=False, horizon=8)
    return LTVMPC(settings, ROBOT, path(LINE), ls, OBJ.size, OBJ.mu_pusher, V_NOM,
                  fault_injector=fault_injector)


class _FailOn:
    """An injector failing the solves of the given (1-based) steps; counts its calls."""

    def __init__(self, *steps: int) -> None:
        self.steps, self.calls = set(steps), 0

    def __call__(self) -> bool:
        self.calls += 1
        return self.calls in self.steps


def _run(ctrl: LTVMPC, n: int, sign: float) -> list:
    """n steps on the line from a mirrored lateral error, the package off-centre."""
    robot, obj, cmd = displaced(ctrl.reference, T_LINE,
                                np.array([0.0, 0.06 * sign, 0.02 * sign, 0.0, 0.0]), 0.03 * sign)
    ctrl.reset(*cmd)
    steps, nxt = [], np.array(cmd)
    for k in range(n):
        st = ctrl.step(Measurement(T_LINE + 0.1 * k, robot, nxt, obj))
        steps.append(st)
        nxt = np.array(st.next_command)
    return steps


@pytest.mark.parametrize("sign", [1.0, -1.0])
@pytest.mark.parametrize("solver", ["piqp", "riccati"])
def test_an_injected_failure_falls_back_on_the_shifted_plan_and_keeps_the_iteration_count(
        solver: str, sign: float) -> None:
    clean = _run(_controller(solver), 3, sign)
    inj = _FailOn(2)
    faulty = _run(_controller(solver, inj), 3, sign)
    assert inj.calls == 3  # once per step
    assert all(s.status is Status.SOLVED and s.solver_status == "solved" for s in clean)
    # the step before the injection is the clean controller's
    assert faulty[0].status is Status.SOLVED and faulty[0].solver_status == "solved"
    assert faulty[0].inputs == clean[0].inputs
    hit = faulty[1]
    assert hit.status is Status.FALLBACK_SHIFT and not hit.status.ok
    assert hit.solver_status == "injected_failure"
    # the solve did run: its iteration count is the clean controller's for the same QP
    assert isinstance(hit.iterations, int) and hit.iterations > 0
    assert hit.iterations == clean[1].iterations
    # the fallback: the first plan's second input, no forces, no slack
    assert hit.inputs == pytest.approx(tuple(faulty[0].plan.inputs[1]), abs=1e-12)
    assert hit.inputs != pytest.approx(clean[1].inputs, abs=1e-9)
    assert all(math.isnan(f) for f in hit.forces) and math.isnan(hit.push_slack)
    # the injector answering False again: solved, and the failure count back to 0
    assert faulty[2].status is Status.SOLVED and faulty[2].solver_status == "solved"


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_an_injected_failure_without_a_plan_to_shift_brakes(sign: float) -> None:
    ctrl = _controller("piqp", lambda: True)
    st = _run(ctrl, 1, sign)[0]
    assert st.status is Status.FALLBACK_BRAKE and st.plan is None
    assert st.solver_status == "injected_failure" and st.iterations > 0
    assert ctrl.failures == 1
    # braking: the acceleration opposes the commanded speed
    v, w = st.command
    assert st.inputs[0] * v < 0.0
    assert st.inputs[1] * w <= 0.0


def test_without_an_injector_no_step_reports_an_injected_failure() -> None:
    ctrl = _controller("piqp")
    assert ctrl.fault_injector is None
    assert all(s.solver_status == "solved" for s in _run(ctrl, 2, 1.0))
