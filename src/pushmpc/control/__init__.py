"""The LTV-MPC controller (paper, Section "MPC Controller Formulation", Algorithm 1)."""

from pushmpc.control.mpc import LTVMPC, MPCSettings, StepInfo

__all__ = ["LTVMPC", "MPCSettings", "StepInfo"]
