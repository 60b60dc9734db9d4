"""RunLogger's batched footprint clearance equals the per-step function, in and out of contact."""

import numpy as np

from pushmpc.model.params import RobotParams
from pushmpc.planning.footprint import footprint_clearance
from pushmpc.simulation import _clearances


def test_batched_clearance_equals_footprint_clearance():
    rng = np.random.default_rng(11)
    robot = RobotParams()
    size = (0.3, 0.2)
    n = 400
    R = np.column_stack([rng.uniform(-1, 1, n), rng.uniform(-1, 1, n), rng.uniform(-4, 4, n)])
    O = np.column_stack([rng.uniform(-1, 1, n), rng.uniform(-1, 1, n), rng.uniform(-4, 4, n)])
    ref = np.array([footprint_clearance(r, o, size, robot) for r, o in zip(R, O, strict=True)])
    assert (ref == 0.0).sum() > 20 and (ref > 0.1).sum() > 20  # both regimes are exercised
    np.testing.assert_allclose(_clearances(R, O, size, robot), ref, rtol=0, atol=1e-12)
