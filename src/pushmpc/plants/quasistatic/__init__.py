"""Quasi-static pushing plant: a velocity-controlled unicycle pushes a box with a flat bumper.

Physics
-------
The robot is a kinematic unicycle whose actual velocity follows the ``(v, ω)`` command under
acceleration and speed limits; each control period is integrated in substeps
(:mod:`.kinematics`). The box moves only because it is pushed, quasi-statically: its twist is
parallel to ``H w`` for the contact wrench ``w`` (ellipsoidal limit surface, maximal
dissipation), with Coulomb friction at the contact points (:mod:`.modes`). The contact points
come from the separating-axis test between the bumper's front face and the box outline
(:mod:`.contact`). The tiny complementarity problem is solved exactly every substep by
enumerating its modes, and the box is moved in the robot frame in a form that keeps the contact
exactly, with events (a face turning flush, a corner reaching a bumper end, a bumper end
reaching a corner) located inside the substep (:mod:`.plant`).

Modules: :mod:`.contact` (contact geometry and manifold), :mod:`.modes` (friction law, contact
modes and their solve, :class:`ContactState`), :mod:`.kinematics` (unicycle and relative-motion
primitives), :mod:`.plant` (:class:`QuasiStaticPlant`, its integrator and event handling).

Scope: the bumper is the only part of the robot that touches the box (a box beside or behind
the robot body is not collided with); the robot is velocity-controlled and never stalls under
the load; the box has no inertia (it stops the instant contact is lost). All quantities are SI;
the plant is deterministic (no randomness, no threads). It imports only NumPy, the friction law
(:mod:`pushmpc.model.limit_surface`), the parameter types, :func:`pushmpc.geometry.pose_ahead`
and :class:`pushmpc.interfaces.Measurement`: nothing of the controller.
"""

from __future__ import annotations

from pushmpc.plants.quasistatic.contact import CLOSE_GAP, GAP_TOL, SNAP_ANGLE
from pushmpc.plants.quasistatic.modes import MODE_NAMES, ContactState
from pushmpc.plants.quasistatic.plant import DEFAULT_MAX_SUBSTEP, QuasiStaticPlant

__all__ = ["CLOSE_GAP", "DEFAULT_MAX_SUBSTEP", "GAP_TOL", "MODE_NAMES", "SNAP_ANGLE",
           "ContactState", "QuasiStaticPlant"]
