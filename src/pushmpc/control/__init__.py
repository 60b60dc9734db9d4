"""The LTV-MPC controller (paper, Section "MPC Controller Formulation", Algorithm 1)."""

from pushmpc.control.mpc import LTVMPC, RobotReference
from pushmpc.control.settings import QP_SOLVERS, MPCSettings

__all__ = ["LTVMPC", "QP_SOLVERS", "MPCSettings", "RobotReference"]
