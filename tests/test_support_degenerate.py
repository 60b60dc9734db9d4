"""No allowed support distribution crashes a plant or the controller (issue 20).

``pressure = "corners"`` with the centre of pressure on a corner put the whole weight on one
point: zero breakaway torque, and the quasi-static plant raised (exit 1). That is refused at
load now (``params.COM_MARGIN``); here the edges of what is still allowed are searched:
corner loads at the margin, a linear pressure on its kern's boundary, grids with all the weight
in one cell (a 100 × 100 grid: a cell of 3 mm), tiny and huge values, small boxes. Each case is
validated like a scenario, its limit surface built, the controller made from it (it now takes
``[object]``'s own law) and the quasi-static plant stepped with an off-centre turning push.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pushmpc.model.limit_surface import LimitSurface
from pushmpc.model.params import COM_MARGIN
from pushmpc.scenario import ScenarioError, scenario_from_dict
from pushmpc.simulation import make_controller, make_plant

FAST = settings(max_examples=40, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow])
_LIM = 0.5 - COM_MARGIN


def _scenario(obj: dict, plant: str = "quasistatic", duration: float = 1.0):
    return scenario_from_dict({
        "plant": plant, "duration": duration, "object": obj,
        "task": {"object_offset": 0.04, "initial_error": [0.0, 0.01, 0.05, 0.0, 0.0],
                 "segments": [{"kind": "arc", "radius": 1.0, "angle_deg": 30.0}]}})


def _exercise(obj: dict, steps: int = 8) -> None:
    """Limit surface, controller and quasi-static plant of ``obj``: all finite, no raise."""
    sc = _scenario(obj)
    ls = LimitSurface.for_object(sc.object)
    assert math.isfinite(ls.m_max) and ls.m_max > 0.0
    ctrl = make_controller(sc)
    assert np.isfinite(ctrl._Hv).all()
    with make_plant(sc, policy=ctrl) as plant:
        meas = plant.reset()
        for _ in range(steps):
            step = ctrl.step(meas)
            assert np.isfinite(step.command).all()
            meas = plant.step(step.command)
            assert np.isfinite(meas.object_pose).all() and np.isfinite(meas.robot_pose).all()


_size = st.tuples(st.sampled_from([0.01, 0.05, 0.3, 1.0]), st.sampled_from([0.01, 0.3, 2.0]))


@st.composite
def _corners(draw) -> dict:
    L, W = draw(_size)
    u = draw(st.sampled_from([-1.0, -0.999, 0.0, 0.5, 0.999, 1.0]) | st.floats(-1.0, 1.0))
    v = draw(st.sampled_from([-1.0, 0.0, 1.0]) | st.floats(-1.0, 1.0))
    return {"size": [L, W], "pressure": "corners",
            "com_offset": [u * _LIM * L, v * _LIM * W]}


@st.composite
def _linear(draw) -> dict:
    L, W = draw(_size)
    a = draw(st.sampled_from([0.0, 1.0, 0.5]) | st.floats(0.0, 1.0))  # share of the kern in x
    sx, sy = draw(st.sampled_from([1.0, -1.0])), draw(st.sampled_from([1.0, -1.0]))
    k = 1.0 - 1e-9  # on the kern's boundary: the pressure zero at a corner
    return {"size": [L, W], "com_offset": [sx * k * a * L / 6.0, sy * k * (1.0 - a) * W / 6.0]}


@st.composite
def _grid(draw) -> dict:
    L, W = draw(_size)
    nx, ny = draw(st.sampled_from([1, 2, 7, 100])), draw(st.sampled_from([1, 3, 100]))
    i, j = draw(st.integers(0, nx - 1)), draw(st.integers(0, ny - 1))
    peak = draw(st.sampled_from([1.0, 1e-300, 2.3e-308, 1e300, 1.7e308]))
    rest = draw(st.sampled_from([0.0, 0.0, 1e-12, 1.0]))
    low = rest * peak if rest < 1 else peak
    low = 0.0 if low < 2.3e-308 else low  # a subnormal is refused at load (tested elsewhere)
    g = [[low] * ny for _ in range(nx)]
    g[i][j] = peak
    return {"size": [L, W], "pressure_grid": g}


@FAST
@given(obj=st.one_of(_corners(), _linear(), _grid()))
def test_no_allowed_distribution_crashes_the_quasistatic_plant_or_the_controller(obj) -> None:
    try:
        _scenario(obj)
    except ScenarioError as exc:  # only a value the loader refuses for another reason
        pytest.fail(f"an allowed distribution was refused: {exc}")
    _exercise(obj)


@pytest.mark.parametrize("obj", [
    {"pressure": "corners", "com_offset": [0.147, -0.147]},
    {"pressure": "corners", "com_offset": [0.147, 0.0]},
    {"pressure": "corners", "com_offset": [-0.0049, 0.0049], "size": [0.01, 0.01]},
    {"com_offset": [0.05 - 1e-12, 0.0]},
    {"pressure_grid": [[0.0] * 100 for _ in range(99)] + [[0.0] * 99 + [1.0]]},
    {"pressure_grid": [[1.7e308, 1.7e308], [1.7e308, 0.0]]},
])
def test_the_edges_of_the_allowed_region_run(obj) -> None:
    _exercise(obj, steps=20)


@pytest.mark.parametrize("obj", [
    {"pressure": "corners", "com_offset": [0.147, -0.147]},
    {"pressure_grid": [[0.0] * 20 for _ in range(19)] + [[0.0] * 19 + [1.0]]},
])
def test_the_edges_of_the_allowed_region_run_on_mujoco(obj) -> None:
    """A few of the cases on MuJoCo (slow: a short closed loop each)."""
    pytest.importorskip("mujoco")
    from pushmpc.simulation import simulate

    res = simulate(_scenario(obj, "mujoco", duration=1.0))
    assert res.failure is None
    assert np.isfinite(res.log["obj_x"]).all() and np.isfinite(res.log["obj_theta"]).all()
