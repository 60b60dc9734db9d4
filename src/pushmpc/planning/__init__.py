"""Multi-push plans: which face to push along which path, and how to get from face to face.

The complete manipulation task of the paper (Section "Complete manipulation task") takes the
package from a start pose to a goal pose in several pushing actions; between two pushes the robot
repositions itself: it steps back from the package, goes around it on a circle and approaches
the next face slowly until the contact is detected.

The package sits below the scenario layer: it takes the robot as
:class:`~pushmpc.model.params.RobotParams` and paths as :class:`~pushmpc.model.params.Segment`,
never a scenario file. Its modules:

- :mod:`~pushmpc.planning.pushes`: the faces of the box, face-centred pushes
  (:class:`PushAction`, :class:`PushReference`, their exact nominal composition) and the
  three-push template :func:`plan_pushes`;
- :mod:`~pushmpc.planning.robot_reference`: robot-only references made of start-stop legs
  (:class:`RobotPathReference`);
- :mod:`~pushmpc.planning.repositioning`: the back / around / approach manoeuvre between two
  pushes (:func:`plan_repositioning`);
- :mod:`~pushmpc.planning.footprint`: the robot's footprint and its clearance from the box;
- :mod:`~pushmpc.planning.errors`: :class:`PlanningError`;
- :mod:`~pushmpc.planning.workspace`: the room (:class:`Workspace`: bounds, obstacles,
  clearance) and swept-footprint checks; :mod:`~pushmpc.planning.sweeps` the footprints a push
  or a manoeuvre sweeps;
- :mod:`~pushmpc.planning.planner`: goal-directed planning on any face among obstacles
  (:class:`PushPlanner`, :class:`TaskPlan`, :class:`SearchSettings`), with
  :mod:`~pushmpc.planning.dubins` (vectorised Dubins paths), :mod:`~pushmpc.planning.faces`,
  :mod:`~pushmpc.planning.extent` (exact swept bounding boxes), :mod:`~pushmpc.planning.search`,
  :mod:`~pushmpc.planning.triple` and :mod:`~pushmpc.planning.repo_oracle`;

The executive that runs a plan in closed loop, :class:`~pushmpc.task.ManipulationTask`, lives
in :mod:`pushmpc.task`, above this package: planning never imports the controller.
"""

from __future__ import annotations

from pushmpc.planning.errors import PlanningError
from pushmpc.planning.footprint import (
    bounding_radius,
    footprint_clearance,
    polygon_distance,
    robot_footprint,
)
from pushmpc.planning.pushes import (
    FACES,
    PlannerSettings,
    PushAction,
    PushReference,
    compose_push,
    compose_pushes,
    face_geometry,
    min_push_arc_radius,
    plan_pushes,
)
from pushmpc.planning.repositioning import Repositioning, RepositionSettings, plan_repositioning
from pushmpc.planning.robot_reference import RobotLeg, RobotPathReference, RobotSegment
from pushmpc.planning.workspace import Workspace, WorkspaceError

__all__ = [
    "FACES",
    "PlannerSettings",
    "PlanningError",
    "PushAction",
    "PushReference",
    "RepositionSettings",
    "Repositioning",
    "RobotLeg",
    "RobotPathReference",
    "RobotSegment",
    "Workspace",
    "WorkspaceError",
    "bounding_radius",
    "compose_push",
    "compose_pushes",
    "face_geometry",
    "footprint_clearance",
    "min_push_arc_radius",
    "plan_pushes",
    "plan_repositioning",
    "polygon_distance",
    "robot_footprint",
]

from pushmpc.planning.planner import PushPlanner, SearchSettings, TaskPlan

__all__ += ["PushPlanner", "SearchSettings", "TaskPlan"]
