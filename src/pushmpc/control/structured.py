"""The ``riccati`` QP backend: the MPC's QP solved stage-wise (:mod:`pushmpc.control.riccati`).

:class:`RiccatiBackend` has the interface of the sparse backends in
:mod:`pushmpc.control.solvers` (``update(q, A_eq data, b_eq, l_in, u_in)``, ``solve(x0)``): it
reads the stage blocks back from the sparse data through the :class:`StageLayout` the
controller gives it, so any caller of that interface gets the same QP solved. The controller
itself skips the sparse fill and hands the blocks over directly (:meth:`update_stages`).

When the interior point has not converged after :data:`ITER_CAP` iterations (it takes 5–12 on
the line and curve studies; an active pushing slack, e.g. a robot still turning when it meets
the package, or a package overhanging the bumper can take it thousands), the same QP is filled
into the sparse form and solved by PIQP: ``solver_status`` then reads e.g. ``"solved (piqp;
riccati: max_iter_reached)"``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pushmpc.control.riccati import solve_stage_qp
from pushmpc.control.solvers import QPData, QPSolution

__all__ = ["RiccatiBackend", "StageLayout"]

_STATUS = ("solved", "max_iter_reached", "numerics")
#: The riccati iterations tried before the step is handed to PIQP (``max_iter`` if smaller).
ITER_CAP = 100


@dataclass(frozen=True)
class StageLayout:
    """Where the stage blocks sit in the controller's sparse QP, and its constant data."""

    horizon: int
    push: bool
    Q: NDArray[np.float64]
    """Stage error weights diag(Q)."""
    P: NDArray[np.float64]
    """Terminal error weights diag(P)."""
    R_u: NDArray[np.float64]
    R_f: NDArray[np.float64]
    R_du: NDArray[np.float64]
    slack_weight: float
    u_max: NDArray[np.float64]
    du_max: NDArray[np.float64]
    ix_Ad: NDArray[np.int64]
    ix_Bd: NDArray[np.int64]
    ix_Me: NDArray[np.int64]
    ix_W: NDArray[np.int64]
    r_dyn: NDArray[np.int64]
    r_push: NDArray[np.int64]
    r_rate: NDArray[np.int64]


class RiccatiBackend:
    """Structure-exploiting interior point (compiled): O(p) per iteration."""

    name = "riccati"

    #: Tightest tolerance it reaches reliably on the pushing QP (measured on the line study:
    #: no failures at 1e-8, 22 of 101 steps failing at 1e-9, 96 at 1e-10); use PIQP below it.
    MIN_TOL = 1e-8

    def __init__(self, qp: QPData, tol: float, max_iter: int, layout: StageLayout,
                 fallback: bool = True) -> None:
        if tol < self.MIN_TOL:
            raise ValueError(f"controller.qp_tol: the riccati solver reaches at most "
                             f"{self.MIN_TOL:g} (got {tol:g}); use solver = \"piqp\" for a "
                             "tighter tolerance")
        self.layout = L = layout
        self.tol, self.max_iter = float(tol), int(max_iter)
        p = L.horizon
        self.n = qp.P.shape[0]
        self.Ad = np.zeros((p, 5, 5))
        self.Bd = np.zeros((p, 5, 2))
        self.cv = np.zeros((p, 5))
        self.e0 = np.zeros(5)
        self.u_prev = np.zeros(2)
        self.W = np.zeros((3, 4))
        self.py = 0.0
        self.bp = np.zeros((p, 3))
        self._no_ws = np.zeros(self.n)
        self.qp = qp
        self.fallback = fallback
        """Solve with PIQP where riccati has not converged (see the module docstring)."""
        self._piqp: Any = None
        self._sparse: tuple[NDArray[np.float64], ...] | None = None

    def update(self, q: NDArray[np.float64], Aeq_data: NDArray[np.float64],
               beq: NDArray[np.float64], l_in: NDArray[np.float64],
               u_in: NDArray[np.float64]) -> None:
        """The sparse interface: read the blocks back (``e_0`` enters through ``b_eq``)."""
        self._sparse = (q.copy(), Aeq_data.copy(), beq.copy(), l_in.copy(), u_in.copy())
        L = self.layout
        p = L.horizon
        self.Ad[0] = 0.0
        if p > 1:
            self.Ad[1:] = -Aeq_data[L.ix_Ad].reshape(p - 1, 5, 5)
        self.Bd[:] = -Aeq_data[L.ix_Bd].reshape(p, 5, 2)
        self.cv[:] = beq[L.r_dyn]
        self.e0[:] = 0.0
        r0 = L.r_rate[0]
        self.u_prev[:] = 0.5 * (l_in[r0] + u_in[r0])
        if L.push:
            Me = Aeq_data[L.ix_Me[:6]].reshape(3, 2)
            self.py = float(-Me[0, 1])
            self.W[:] = -Aeq_data[L.ix_W[:12]].reshape(3, 4)
            self.bp[:] = beq[L.r_push]

    def update_stages(self, Ad: NDArray[np.float64], Bd: NDArray[np.float64],
                      cv: NDArray[np.float64], e0: NDArray[np.float64],
                      u_prev: NDArray[np.float64], W: NDArray[np.float64] | None = None,
                      py: float = 0.0, bp: NDArray[np.float64] | None = None) -> None:
        """The direct interface: dynamics ``e_{i+1} = A_i e_i + B_i u_i + c_i`` from ``e_0``,
        the last input, and the pushing rows' ``W``, ``p_y`` and right-hand sides ``b``."""
        self._sparse = None
        self.Ad, self.Bd, self.cv = Ad, Bd, cv
        self.e0 = np.ascontiguousarray(e0, dtype=float)
        self.u_prev = np.ascontiguousarray(u_prev, dtype=float)
        if self.layout.push:
            if W is None or bp is None:
                raise ValueError("W, bp: the pushing rows are required with the constraint on")
            self.W, self.py, self.bp = W, float(py), bp

    def solve(self, x0: NDArray[np.float64] | None = None) -> QPSolution:
        L = self.layout
        out = np.empty(self.n)
        status, it = solve_stage_qp(
            self.Ad, self.Bd, self.cv, self.e0, self.u_prev, L.Q, L.P, L.R_u, L.R_f, L.R_du,
            L.slack_weight, L.u_max, L.du_max, self.W, self.py, self.bp, L.push,
            self._no_ws if x0 is None else x0, x0 is not None, self.tol,
            min(self.max_iter, ITER_CAP) if self.fallback else self.max_iter, out)
        ok = status == 0 and bool(np.isfinite(out).all())
        if ok or not self.fallback:
            return QPSolution(ok, _STATUS[status], out if ok else None, int(it))
        if self._piqp is None:
            from pushmpc.control.solvers import PIQPBackend

            self._piqp = PIQPBackend(self.qp, self.tol, self.max_iter)
        self._piqp.update(*self.sparse_data())
        sol = self._piqp.solve(x0)
        return QPSolution(sol.ok, f"{sol.status} (piqp; riccati: {_STATUS[status]})", sol.x,
                          int(it) + sol.iterations)

    def sparse_data(self) -> tuple[NDArray[np.float64], ...]:
        """The current QP in the sparse form of :class:`QPData`: ``(q, A_eq data, b_eq, l_in,
        u_in)`` (given to :meth:`update`, or filled from the blocks of :meth:`update_stages`)."""
        if self._sparse is not None:
            return self._sparse
        L, qp = self.layout, self.qp
        p = L.horizon
        q = qp.q.copy()
        q[:2] = -2.0 * L.R_du * self.u_prev  # stage 0's inputs come first
        Ax = qp.Aeq.data.copy()
        if p > 1:
            Ax[L.ix_Ad] = -self.Ad[1:].ravel()
        Ax[L.ix_Bd] = -self.Bd.ravel()
        beq = qp.beq.copy()
        beq[L.r_dyn] = self.cv
        beq[L.r_dyn[0]] += self.Ad[0] @ self.e0
        if L.push:
            Me = np.array([[1.0, -self.py], [0.0, 0.0], [0.0, 1.0]])
            Ax[L.ix_Me] = np.tile(Me.ravel(), p)
            Ax[L.ix_W] = np.tile((-self.W).ravel(), p)
            beq[L.r_push] = self.bp
        lo, hi = qp.l_in.copy(), qp.u_in.copy()
        lo[L.r_rate[0]] = self.u_prev - L.du_max
        hi[L.r_rate[0]] = self.u_prev + L.du_max
        return q, Ax, beq, lo, hi
