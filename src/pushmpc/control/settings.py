"""Settings of the LTV-MPC (the ``[controller]`` table of a scenario file).

The robot's limits (speed, acceleration, jerk) are not here: they are the robot's
(:class:`~pushmpc.model.params.RobotParams`) and the controller reads them from it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

from pushmpc._schema import param

__all__ = ["PAPER_METHOD", "QP_SOLVERS", "MPCSettings"]

#: The settings that select the paper's exact method; the defaults are our robust variant
#: (README, "Uncertainty, sensing and faults"). In a scenario: the same keys in [controller].
PAPER_METHOD: dict[str, Any] = {"object_feedback": False, "friction_margin": 1.0}

#: Selectable QP backends (:mod:`pushmpc.control.solvers`).
QP_SOLVERS = ("piqp", "clarabel", "osqp", "riccati")


@dataclass(frozen=True)
class MPCSettings:
    """Numerical settings of :class:`~pushmpc.control.LTVMPC`; the weights default to the
    paper's gains. The defaults are our robust variant (object feedback on, chosen by the Monte
    Carlo of ``benchmarks/bench_robustness.py``); :meth:`paper` gives the paper's method."""

    horizon: int = param(20, "prediction horizon p [steps]", lo=2, hi=500)
    Ts: float = param(0.1, "control period [s]", lo=0.001, hi=2.0)
    pushing_constraint: bool = param(True, "enforce the pushing (friction-cone) constraint")
    solver: str = param("riccati", "QP solver backend (riccati: compiled stage-wise interior "
                        "point; piqp: the reference)", choices=QP_SOLVERS)
    Q: tuple[float, float, float, float, float] = param(
        (15.0, 20.0, 5.0, 1.0, 1.0), "state weights diag(Q)", lo=0.0, hi=1e8, n=5,
        min_abs=1e-9)
    terminal_scale: float = param(50.0, "P = terminal_scale · Q", lo=0.0, hi=1e8,
                                 min_abs=1e-9)
    R_u: tuple[float, float, float, float, float, float] = param(
        (0.1, 0.1, 1e-3, 1e-3, 1e-3, 1e-3), "input weights diag(R_u) on (a, ε, f_c)", lo=0.0,
        hi=1e8, n=6, min_abs=1e-9)
    R_du: tuple[float, float] = param((0.1, 0.1), "rate weights diag(R_Δu) on (Δa, Δε)",
                                      lo=0.0, hi=1e8, n=2, min_abs=1e-9)
    slack_weight: float = param(1e4, "L1 penalty on the pushing slacks", lo=1e-3,
                                hi=1e12)
    qp_tol: float = param(1e-6, "QP solver absolute/relative tolerance", lo=1e-10, hi=1e-1)
    max_iter: int = param(4000, "QP solver iteration limit", lo=10, hi=10**6)
    object_feedback: bool = param(True, "steer the measured object (not the robot) onto the "
                                  "reference (our extension, the robust default; false: the "
                                  "paper, which tracks the robot)")
    friction_margin: float = param(1.0, "plan the pushing constraint with μ_pusher × this "
                                   "(< 1 expects a slipperier bumper but narrows the curves "
                                   "the controller will follow; the paper and the default: 1)",
                                   lo=0.05, hi=1.0)

    @classmethod
    def paper(cls, **changes: Any) -> MPCSettings:
        """The paper's exact method (:data:`PAPER_METHOD`), other fields default or ``changes``."""
        return replace(cls(), **{**PAPER_METHOD, **changes})
