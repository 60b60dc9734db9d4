"""The batched Taylor scaling-and-squaring exponential against SciPy's Padé expm."""

import numpy as np
import pytest
from scipy.linalg import expm

from pushmpc.model.discretize import batched_expm


@pytest.mark.parametrize("scale", [0.0, 1e-3, 0.05, 0.3, 3.0, 30.0])
def test_batched_expm_matches_scipy(scale):
    M = np.random.default_rng(7).standard_normal((6, 3, 7, 7)) * scale
    ref = expm(M)
    rel = np.abs(batched_expm(M) - ref).max() / max(1.0, np.abs(ref).max())
    assert rel < 1e-12


def test_batched_expm_rejects_bad_input():
    with pytest.raises(ValueError):
        batched_expm(np.ones((3, 2)))
    with pytest.raises(ValueError):
        batched_expm(np.full((2, 2), np.nan))
