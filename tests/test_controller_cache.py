"""The controller's reference sample cache is transparent at any grid time, including times whose
product with the half step is a whole number (a cache index computed as t·h instead of t/h would
read the wrong samples there)."""

from __future__ import annotations

import numpy as np
import pytest

from pushmpc.model.params import Segment
from test_controller import controller, path


@pytest.mark.parametrize("t", [20.0, 40.0, 0.0, 0.05])
def test_cached_reference_samples_are_the_reference_at_every_grid_time(t: float) -> None:
    ctrl = controller(path((Segment("line", length=10.0),)))
    h = 0.5 * ctrl.settings.Ts
    n = 2 * ctrl.horizon + 1
    ctrl._reference(0.0, n)  # fill the cache from the start
    xi, v = ctrl._reference(t, n)
    xi_r, v_r = ctrl.reference.robot(t + h * np.arange(n))
    np.testing.assert_allclose(xi, xi_r, rtol=0, atol=1e-12)
    np.testing.assert_allclose(v, v_r, rtol=0, atol=1e-12)
