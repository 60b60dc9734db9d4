"""pushmpc — LTV-MPC for nonprehensile pushing with a nonholonomic mobile robot.

Implements Bertoncelli, Ruggiero & Sabattini, "Linear Time-Varying MPC for Nonprehensile
Object Manipulation with a Nonholonomic Mobile Robot", with a quasi-static and a MuJoCo plant.
"""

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
from pushmpc.scenario import Scenario, ScenarioError, load_scenario

__version__ = "0.1.0"

__all__ = [
    "B_U",
    "LimitSurface",
    "Scenario",
    "ScenarioError",
    "__version__",
    "contact_overlap",
    "discretize",
    "error_dynamics",
    "error_jacobians",
    "friction_cone_angle",
    "grasp_matrix",
    "line_contact_grasp_matrix",
    "load_scenario",
    "rectangle_grasp_matrix",
    "tracking_error",
    "unicycle_dynamics",
]
