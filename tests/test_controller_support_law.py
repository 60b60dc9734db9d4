"""The controller is told the support law of the package it assumes (issue 20): ``[object]``'s
own limit surface (``LimitSurface.for_object``) when it sets ``com_offset`` or
``pressure_grid``, the nominal law otherwise; never ``[true_object]``'s, which only the plant
has. Covers every place a controller is built: the path controller (``make_controller``,
``LTVMPC.for_object``) and the goal task's push and repositioning controllers."""

from __future__ import annotations

import numpy as np
import pytest

from pushmpc.model.limit_surface import LimitSurface
from pushmpc.scenario import scenario_from_dict
from pushmpc.simulation import make_controller, make_task

_OBJECTS = [
    {"com_offset": [0.03, -0.02]},
    {"pressure": "corners", "com_offset": [0.1, 0.12]},
    {"pressure_grid": [[1.0, 0.0], [3.0, 0.5]]},
    {"size": [0.4, 0.3], "mass": 3.0, "com_offset": [0.0, 0.04]},
]


def _path(obj: dict, true: dict | None = None) -> dict:
    data = {"object": obj, "task": {"segments": [{"kind": "line", "length": 1.0}]}}
    if true is not None:
        data["true_object"] = true
    return data


def _nominal(obj) -> LimitSurface:
    return LimitSurface.for_support(obj.size[0], obj.size[1], obj.mass, obj.mu_ground,
                                    obj.pressure)


@pytest.mark.parametrize("obj", _OBJECTS)
def test_the_path_controller_takes_the_objects_own_limit_surface(obj) -> None:
    sc = scenario_from_dict(_path(obj))
    own = LimitSurface.for_object(sc.object)
    assert own.m_max != pytest.approx(_nominal(sc.object).m_max, rel=1e-3)  # a real change
    ctrl = make_controller(sc)
    assert ctrl.limit_surface == own
    np.testing.assert_array_equal(ctrl._Hv, own.velocity_matrix(sc.task.speed, own.f_max))


@pytest.mark.parametrize("obj", [{}, {"pressure": "corners"}, {"size": [0.4, 0.3]}])
def test_without_a_distribution_the_controller_keeps_the_nominal_law(obj) -> None:
    sc = scenario_from_dict(_path(obj))
    assert make_controller(sc).limit_surface == _nominal(sc.object)


@pytest.mark.parametrize("true", [{"com_offset": [0.03, -0.02]},
                                  {"pressure_grid": [[1.0, 0.0], [3.0, 0.5]]}])
def test_the_true_objects_law_stays_with_the_plant(true) -> None:
    """[true_object] is what the plant has: the controller does not know it."""
    sc = scenario_from_dict(_path({}, true))
    assert make_controller(sc).limit_surface == _nominal(sc.object)
    assert LimitSurface.for_object(sc.plant_object) != _nominal(sc.object)
    both = scenario_from_dict(_path({"com_offset": [0.0, 0.02]}, {"com_offset": [0.03, -0.02]}))
    assert make_controller(both).limit_surface == LimitSurface.for_object(both.object)


def test_the_goal_tasks_controllers_take_the_objects_own_limit_surface() -> None:
    base = {"task": {"start": [0.0, 0.0, 0.0], "goal": [1.0, 0.0, 0.0]}}
    for obj, want in (({"com_offset": [0.03, -0.02]}, "own"), ({}, "nominal")):
        sc = scenario_from_dict({**base, "object": obj})
        task = make_task(sc)
        ls = LimitSurface.for_object(sc.object) if want == "own" else _nominal(sc.object)
        assert task._ls == ls
        assert task.controller.limit_surface == ls  # the first push's controller
