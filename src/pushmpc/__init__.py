"""pushmpc — LTV-MPC for nonprehensile pushing with a nonholonomic mobile robot.

Implements Bertoncelli, Ruggiero & Sabattini, "Linear Time-Varying MPC for Nonprehensile
Object Manipulation with a Nonholonomic Mobile Robot", with a quasi-static and a MuJoCo plant.

Layers, bottom to top (each imports only those below it):

1. ``pushmpc.model`` (equations, :class:`RobotParams`, :class:`ObjectParams`, :class:`Segment`),
   ``pushmpc.interfaces`` (:class:`Measurement`, :class:`ControlStep`, :class:`Status`);
2. ``pushmpc.reference``, ``pushmpc.control`` (:class:`LTVMPC`), ``pushmpc.plants``;
3. ``pushmpc.planning`` (the multi-push planner and :class:`ManipulationTask`);
4. ``pushmpc.scenario`` (TOML files), ``pushmpc.simulation`` (:func:`simulate`),
   ``pushmpc.experiments`` and the ``pushmpc`` command line.
"""

from pushmpc.control import LTVMPC, MPCSettings
from pushmpc.interfaces import ControlStep, Measurement, Plan, Plant, Policy, Status
from pushmpc.model import (
    B_U,
    LimitSurface,
    contact_overlap,
    discretize,
    error_dynamics,
    error_jacobians,
    friction_cone_angle,
    grasp_matrix,
    line_contact_grasp_matrix,
    rectangle_grasp_matrix,
    tracking_error,
    unicycle_dynamics,
)
from pushmpc.model.params import ObjectParams, RobotParams, Segment
from pushmpc.planning import PlanningError
from pushmpc.plants import create_plant, register_plant
from pushmpc.scenario import Scenario, ScenarioError, load_scenario, scenario_from_dict
from pushmpc.simulation import (
    SimulationResult,
    make_controller,
    make_plant,
    make_policy,
    make_task,
    simulate,
)
from pushmpc.task import ManipulationTask

__version__ = "0.2.0"

__all__ = [
    "B_U",
    "LTVMPC",
    "ControlStep",
    "LimitSurface",
    "MPCSettings",
    "ManipulationTask",
    "Measurement",
    "ObjectParams",
    "Plan",
    "PlanningError",
    "Plant",
    "Policy",
    "RobotParams",
    "Scenario",
    "ScenarioError",
    "Segment",
    "SimulationResult",
    "Status",
    "__version__",
    "contact_overlap",
    "create_plant",
    "discretize",
    "error_dynamics",
    "error_jacobians",
    "friction_cone_angle",
    "grasp_matrix",
    "line_contact_grasp_matrix",
    "load_scenario",
    "make_controller",
    "make_plant",
    "make_policy",
    "make_task",
    "rectangle_grasp_matrix",
    "register_plant",
    "scenario_from_dict",
    "simulate",
    "tracking_error",
    "unicycle_dynamics",
]
