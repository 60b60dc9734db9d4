"""QP backends for the MPC: the same QP, handed to PIQP or Clarabel (interior point) or OSQP (ADMM).

The QP is given in split form ``min ½ xᵀPx + qᵀx`` s.t. ``A_eq x = b_eq``,
``l_in ≤ A_in x ≤ u_in``, ``x_l ≤ x ≤ x_u`` with fixed sparsity; per step only ``q``, the values
of ``A_eq`` (in its CSC data order), ``b_eq`` and the inequality bounds ``l_in``, ``u_in``
change. ``benchmarks/bench_controller.py`` compares the backends (see the README's performance
table for the measurements behind PIQP being the default).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

__all__ = [
    "BACKENDS", "ClarabelBackend", "OSQPBackend", "PIQPBackend", "QPData", "QPSolution",
    "make_backend",
]


@dataclass(frozen=True)
class QPData:
    """The QP in split form (see the module docstring); matrices CSC with sorted indices."""

    P: sp.csc_matrix
    q: NDArray[np.float64]
    Aeq: sp.csc_matrix
    beq: NDArray[np.float64]
    A_in: sp.csc_matrix
    l_in: NDArray[np.float64]
    u_in: NDArray[np.float64]
    xl: NDArray[np.float64]
    xu: NDArray[np.float64]

    def unpack(self) -> tuple:
        return (self.P, self.q, self.Aeq, self.beq, self.A_in, self.l_in, self.u_in, self.xl,
                self.xu)


@dataclass(frozen=True)
class QPSolution:
    """Result of one solve: ``ok`` only when the solver reports an accurate optimum."""

    ok: bool
    status: str
    x: NDArray[np.float64] | None
    iterations: int


def _tag(M: sp.csc_matrix, offset: int) -> sp.csc_matrix:
    T = M.copy()
    T.data = np.arange(offset + 1, offset + 1 + M.nnz, dtype=float)
    return T


class OSQPBackend:
    """OSQP ≥ 1.0 (ADMM). Equalities become rows with ``l = u``, bounds identity rows.

    ADMM's step size ρ matters on the MPC's QP. With the pushing constraint the QP has
    *L1-penalised* columns (the slacks: no curvature, a large linear cost ``slack_weight``), which
    make it LP-like; OSQP's adaptive ρ and its duality-gap test then stall: on the paper's line
    study (φ = 0.2 m, p = 20, tolerance 1e-6) 251 of 261 steps missed the tolerance in 4000
    iterations. For such a QP the backend holds ρ at :attr:`LP_RHO` (adaptive ρ off) and stops on
    the primal and dual residuals alone (``check_dualgap`` off): 0 of 261 steps failed, the
    same final error as PIQP (0.55 mm), ≈ 850 iterations and ≈ 7 ms per step (PIQP: 11
    iterations, 0.9 ms). Both changes are needed: either alone still failed on most steps. A QP
    without such columns (the pushing constraint off) keeps OSQP's defaults, which converge there
    in ≈ 50 iterations, while the fixed small ρ failed on 399 of its 401 steps.
    """

    name = "osqp"

    LP_RHO = 1e-3
    """ρ held fixed on a QP with L1-penalised columns (measured: 3e-4 … 1e-3 work, 1e-2
    is slower, ≥ 0.1 stalls)."""

    def __init__(self, qp: QPData, tol: float, max_iter: int) -> None:
        P, q, Aeq, beq, A_in, l_in, u_in, xl, xu = qp.unpack()
        import osqp

        n = P.shape[0]
        self.meq, self.m_in = Aeq.shape[0], A_in.shape[0]
        eye = sp.identity(n, format="csc")
        ne, ni = Aeq.nnz, A_in.nnz
        # Stack tagged copies (tags 1..nnz) to learn where every block entry lands.
        stacked = sp.vstack([_tag(Aeq, 0), _tag(A_in, ne), _tag(eye, ne + ni)], format="csc")
        stacked.sort_indices()
        tags = stacked.data.astype(np.int64) - 1
        values = np.concatenate([Aeq.data, A_in.data, eye.data])
        self.eq_pos = np.empty(ne, dtype=np.int64)
        where = np.nonzero(tags < ne)[0]
        self.eq_pos[tags[where]] = where
        stacked.data = values[tags]
        self.Ax = stacked.data.copy()
        self.l = np.concatenate([beq, l_in, xl])
        self.u = np.concatenate([beq, u_in, xu])
        # L1-penalised columns: no curvature (zero column of P) but a linear cost.
        Pc = P.tocoo()
        curved = np.zeros(n, dtype=bool)
        nz = Pc.data != 0.0
        curved[Pc.row[nz]] = curved[Pc.col[nz]] = True
        self.lp_like = bool(np.any(~curved & (q != 0.0)))
        options: dict[str, object] = {}
        if self.lp_like:
            options = {"rho": self.LP_RHO, "adaptive_rho": False, "check_dualgap": False}
        self.solver = osqp.OSQP()
        self.solver.setup(P, q, stacked, self.l, self.u, eps_abs=tol, eps_rel=tol,
                          max_iter=max_iter, warm_starting=True, polishing=False, verbose=False,
                          **({"adaptive_rho": True} | options))

    def update(self, q: NDArray[np.float64], Aeq_data: NDArray[np.float64],
               beq: NDArray[np.float64], l_in: NDArray[np.float64],
               u_in: NDArray[np.float64]) -> None:
        self.Ax[self.eq_pos] = Aeq_data
        me, mi = self.meq, self.m_in
        self.l[:me] = beq
        self.u[:me] = beq
        self.l[me:me + mi] = l_in
        self.u[me:me + mi] = u_in
        self.solver.update(q=q, l=self.l, u=self.u, Ax=self.Ax)

    def solve(self, x0: NDArray[np.float64] | None = None) -> QPSolution:
        if x0 is not None:
            self.solver.warm_start(x=x0)
        res = self.solver.solve(raise_error=False)
        status = str(res.info.status)
        ok = status == "solved" and res.x is not None and bool(np.all(np.isfinite(res.x)))
        return QPSolution(ok, status, res.x.copy() if ok else None, int(res.info.iter or 0))


class PIQPBackend:
    """PIQP (proximal interior point, sparse KKT). Takes the split form natively."""

    name = "piqp"

    def __init__(self, qp: QPData, tol: float, max_iter: int) -> None:
        P, q, Aeq, beq, A_in, l_in, u_in, xl, xu = qp.unpack()
        import piqp

        self.Aeq = Aeq.copy()
        self.Aeq.sort_indices()
        s = piqp.SparseSolver()
        s.settings.verbose = False
        s.settings.eps_abs = tol
        s.settings.eps_rel = tol
        # PIQP also checks the duality gap, by default to 1e-8/1e-9 whatever eps_abs says;
        # hold it to the same tolerance as the residuals.
        s.settings.eps_duality_gap_abs = tol
        s.settings.eps_duality_gap_rel = min(tol, 1e-8)
        s.settings.max_iter = max_iter
        # The data change little from step to step: keep the Ruiz scaling of the first setup
        # (measured: update 97 → 23 µs at p = 20).
        s.settings.preconditioner_reuse_on_update = True
        s.setup(P, q, self.Aeq, beq, A_in, l_in, u_in, xl, xu)
        self.solver = s
        self._piqp = piqp

    def update(self, q: NDArray[np.float64], Aeq_data: NDArray[np.float64],
               beq: NDArray[np.float64], l_in: NDArray[np.float64],
               u_in: NDArray[np.float64]) -> None:
        self.Aeq.data[:] = Aeq_data
        self.solver.update(c=q, A=self.Aeq, b=beq, h_l=l_in, h_u=u_in)

    def solve(self, x0: NDArray[np.float64] | None = None) -> QPSolution:
        st = self.solver.solve()
        r = self.solver.result
        ok = st == self._piqp.PIQP_SOLVED and bool(np.all(np.isfinite(r.x)))
        name = str(st).split(".")[-1].removeprefix("PIQP_").lower()
        return QPSolution(ok, name, np.array(r.x) if ok else None, int(r.info.iter))


class ClarabelBackend:
    """Clarabel (interior point, conic form ``A x + s = b``, s in zero/non-negative cones)."""

    name = "clarabel"

    def __init__(self, qp: QPData, tol: float, max_iter: int) -> None:
        P, q, Aeq, beq, A_in, l_in, u_in, xl, xu = qp.unpack()
        import clarabel

        n = P.shape[0]
        self.meq, self.m_in = Aeq.shape[0], A_in.shape[0]
        lo = np.nonzero(np.isfinite(xl))[0]
        hi = np.nonzero(np.isfinite(xu))[0]
        eye = sp.identity(n, format="csr")
        ne = Aeq.nnz
        blocks = [_tag(Aeq, 0), A_in, -A_in, -eye[lo], eye[hi]]
        stacked = sp.vstack(blocks, format="csc")
        stacked.sort_indices()
        tags = stacked.data.copy()
        # rows of A_eq come first; their tags are 1..ne (the rest keep their real values)
        row_idx = stacked.indices
        isq = row_idx < self.meq
        self.eq_pos = np.empty(ne, dtype=np.int64)
        where = np.nonzero(isq)[0]
        self.eq_pos[tags[where].astype(np.int64) - 1] = where
        stacked.data[where] = Aeq.data[tags[where].astype(np.int64) - 1]
        self.A = stacked
        self.xl_f, self.xu_f = xl[lo], xu[hi]
        self.b = np.concatenate([beq, u_in, -l_in, -self.xl_f, self.xu_f])
        st = clarabel.DefaultSettings()
        st.verbose = False
        st.presolve_enable = False
        st.tol_gap_abs = st.tol_gap_rel = st.tol_feas = tol
        st.max_iter = max_iter
        cones = [clarabel.ZeroConeT(self.meq),
                 clarabel.NonnegativeConeT(2 * self.m_in + len(lo) + len(hi))]
        self.solver = clarabel.DefaultSolver(P, q, self.A, self.b, cones, st)
        self._cl = clarabel

    def update(self, q: NDArray[np.float64], Aeq_data: NDArray[np.float64],
               beq: NDArray[np.float64], l_in: NDArray[np.float64],
               u_in: NDArray[np.float64]) -> None:
        self.A.data[self.eq_pos] = Aeq_data
        me, mi = self.meq, self.m_in
        self.b[:me] = beq
        self.b[me:me + mi] = u_in
        self.b[me + mi:me + 2 * mi] = -l_in
        self.solver.update(q=q, b=self.b, A=self.A)

    def solve(self, x0: NDArray[np.float64] | None = None) -> QPSolution:
        r = self.solver.solve()
        status = str(r.status)
        ok = status == "Solved" and bool(np.all(np.isfinite(r.x)))
        return QPSolution(ok, status.lower(), np.array(r.x) if ok else None, int(r.iterations))


Backend = OSQPBackend | PIQPBackend | ClarabelBackend

BACKENDS: dict[str, type[Backend]] = {
    "osqp": OSQPBackend, "piqp": PIQPBackend, "clarabel": ClarabelBackend,
}


def make_backend(name: str, qp: QPData, tol: float, max_iter: int) -> Backend:
    """Instantiate a backend by name (``"piqp"``, ``"osqp"`` or ``"clarabel"``)."""
    try:
        cls = BACKENDS[name]
    except KeyError:
        raise ValueError(f"unknown QP solver {name!r}; choose one of {sorted(BACKENDS)}") from None
    return cls(qp, tol, max_iter)
