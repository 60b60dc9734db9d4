"""The paper's models: unicycle error dynamics, ZOH discretization, contact, limit surface."""

from pushmpc.model.contact import (
    contact_overlap,
    friction_cone_angle,
    grasp_matrix,
    line_contact_grasp_matrix,
    rectangle_grasp_matrix,
)
from pushmpc.model.discretize import discretize
from pushmpc.model.limit_surface import LimitSurface, rectangle_polar_moment
from pushmpc.model.robot import (
    B_U,
    error_dynamics,
    error_jacobians,
    tracking_error,
    unicycle_dynamics,
    wrap_angle,
)

__all__ = [
    "B_U",
    "LimitSurface",
    "contact_overlap",
    "discretize",
    "error_dynamics",
    "error_jacobians",
    "friction_cone_angle",
    "grasp_matrix",
    "line_contact_grasp_matrix",
    "rectangle_grasp_matrix",
    "rectangle_polar_moment",
    "tracking_error",
    "unicycle_dynamics",
    "wrap_angle",
]
