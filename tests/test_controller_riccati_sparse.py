"""The riccati backend's stage layout, as the controller builds it, against the sparse QP the
controller hands PIQP: recorded through the backend interface (``update``/``solve``) and handed
to a :class:`RiccatiBackend` over the riccati controller's layout, it gives PIQP's solution, with
and without the pushing constraint, the package off-centre on either side; and the layout
carries the settings' weights (the four contact-force weights of ``R_u`` included)."""

from __future__ import annotations

import numpy as np
import pytest

from pushmpc.control.structured import RiccatiBackend
from pushmpc.interfaces import Measurement, Status
from test_controller import LINE_ARC, T_ARC, controller, displaced, path


class _Recorder:
    """A backend wrapper keeping a copy of what the controller asked it to solve."""

    def __init__(self, inner) -> None:
        self.inner, self.data, self.solution = inner, None, None

    def update(self, *args) -> None:
        self.data = tuple(np.array(a, dtype=float, copy=True) for a in args)
        self.inner.update(*args)

    def solve(self, x0=None):
        self.solution = self.inner.solve(x0)
        return self.solution


def _step(ctrl, sign: float, py: float):
    e0 = np.array([0.04 * sign, 0.1 * sign, -0.08 * sign, 0.03, 0.06 * sign])
    robot, obj, cmd = displaced(ctrl.reference, T_ARC, e0, py)
    ctrl.reset(*cmd)
    return ctrl.step(Measurement(T_ARC, robot, np.array(cmd), obj))


@pytest.mark.parametrize("constraint", [True, False])
@pytest.mark.parametrize(("sign", "py"), [(1.0, 0.05), (-1.0, -0.05), (1.0, -0.03)])
def test_the_riccati_layout_solves_the_sparse_qp_the_controller_hands_piqp(sign, py, constraint):
    kw = {"horizon": 12, "pushing_constraint": constraint}
    piqp = controller(path(LINE_ARC), solver="piqp", qp_tol=1e-10, **kw)
    ric = controller(path(LINE_ARC), solver="riccati", qp_tol=1e-8, **kw)
    rec = _Recorder(piqp.backend)
    piqp.backend = rec
    step = _step(piqp, sign, py)
    assert step.status is Status.SOLVED and rec.solution.ok
    x_ref = rec.solution.x
    be = RiccatiBackend(piqp.qp, 1e-8, 200, ric.backend.layout)
    be.update(*rec.data)
    sol = be.solve()
    assert sol.ok, sol.status
    assert sol.x.shape == x_ref.shape
    np.testing.assert_allclose(sol.x, x_ref, rtol=0, atol=1e-5)
    # and the riccati controller's own (direct) path plans the same first input
    st2 = _step(ric, sign, py)
    assert st2.status is Status.SOLVED
    np.testing.assert_allclose(st2.inputs, step.inputs, rtol=0, atol=1e-5)
    if constraint:
        np.testing.assert_allclose(st2.forces, step.forces, rtol=0, atol=1e-4)


def test_the_riccati_layout_carries_the_settings_weights():
    R_u = (0.2, 0.3, 1e-3, 2e-3, 3e-3, 4e-3)  # every weight different
    ctrl = controller(path(LINE_ARC), Q=(11.0, 12.0, 13.0, 14.0, 15.0), terminal_scale=7.0,
                      R_u=R_u, R_du=(0.4, 0.5), slack_weight=321.0)
    L = ctrl.backend.layout
    assert L.push and L.horizon == ctrl.horizon
    np.testing.assert_array_equal(L.Q, [11.0, 12.0, 13.0, 14.0, 15.0])
    np.testing.assert_array_equal(L.P, [77.0, 84.0, 91.0, 98.0, 105.0])
    np.testing.assert_array_equal(L.R_u, R_u[:2])
    np.testing.assert_array_equal(L.R_f, R_u[2:])  # one weight per contact force, all four
    np.testing.assert_array_equal(L.R_du, [0.4, 0.5])
    assert L.slack_weight == 321.0
