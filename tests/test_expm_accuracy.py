"""The batched exponential to rounding on each branch of its scaling and degree choice (norms
around the scaling threshold 0.5, tiny and large), with SciPy's expm as the reference, and its
one-line input errors."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from pushmpc.model.discretize import batched_expm, discretize


def scaled_to_norm(norm: float, seed: int = 3, n: int = 6) -> np.ndarray:
    """A random n×n matrix whose 1-norm (max column sum of |·|) is exactly ``norm``."""
    M = np.random.default_rng(seed).standard_normal((n, n))
    return M * (norm / np.abs(M).sum(axis=0).max())


@pytest.mark.parametrize("norm", [1e-12, 1e-6, 0.01, 0.2, 0.49, 0.5, 0.51, 1.0, 1.9, 2.1, 8.0,
                                  100.0])
def test_batched_expm_is_accurate_to_rounding_on_every_branch(norm: float) -> None:
    M = scaled_to_norm(norm)
    ref = expm(M)
    err = np.abs(batched_expm(M) - ref).max() / np.abs(ref).max()
    # to a few ulps times the norm; squaring 8 times (norm 100) loses two more digits
    assert err < (3e-15 * max(1.0, norm) if norm <= 10.0 else 1e-12)


def test_batched_expm_of_a_stack_is_each_exponential() -> None:
    stack = np.stack([scaled_to_norm(x, seed=i) for i, x in enumerate([0.1, 0.7, 5.0, 0.0])])
    got = batched_expm(stack)
    for i in range(4):
        np.testing.assert_allclose(got[i], expm(stack[i]), rtol=1e-13, atol=1e-15)
    # the stack shares one scaling (the largest norm's): the small ones stay exact too
    np.testing.assert_array_equal(batched_expm(np.zeros((2, 3, 3))), np.broadcast_to(np.eye(3),
                                                                                    (2, 3, 3)))


@pytest.mark.parametrize(("M", "match"), [
    (np.ones((3, 2)), r"^expected a stack of square matrices, got shape \(3, 2\)$"),
    (np.ones(4), r"^expected a stack of square matrices, got shape \(4,\)$"),
    (np.full((2, 2), np.nan), r"^matrix exponential of a non-finite matrix$"),
    (np.array([[0.0, np.inf], [0.0, 0.0]]), r"^matrix exponential of a non-finite matrix$"),
])
def test_batched_expm_refuses_bad_input_in_one_line(M: np.ndarray, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        batched_expm(M)


@pytest.mark.parametrize("Ts", [0.0, -0.1, float("nan")])
def test_discretize_refuses_a_non_positive_period_in_one_line(Ts: float) -> None:
    with pytest.raises(ValueError, match=rf"^Ts must be > 0 \(got {Ts}\)$"):
        discretize(np.zeros((2, 2)), np.zeros((2, 1)), Ts)


def test_discretize_returns_independent_arrays() -> None:
    A = scaled_to_norm(2.0, n=3)
    B = np.ones((3, 2))
    Ad, Bd = discretize(A, B, 0.1)
    assert Ad.flags.owndata and Bd.flags.owndata
    Ad[:] = 0.0  # writing one leaves the other intact
    np.testing.assert_allclose(Bd, discretize(A, B, 0.1)[1], rtol=0, atol=0)
