"""Shapes of the batched exponential and of the ZOH discretization: an empty stack, and input
matrices whose leading (horizon) dimensions differ."""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from pushmpc.model.discretize import batched_expm, discretize


def test_the_exponential_of_an_empty_stack_is_an_empty_stack() -> None:
    out = batched_expm(np.zeros((0, 3, 3)))
    assert out.shape == (0, 3, 3)


def test_a_constant_A_with_a_stack_of_B_discretizes_each_stage() -> None:
    rng = np.random.default_rng(5)
    A = rng.standard_normal((3, 3))
    B = rng.standard_normal((4, 3, 2))
    Ad, Bd = discretize(A, B, 0.1)
    assert Ad.shape == (4, 3, 3) and Bd.shape == (4, 3, 2)
    for i in range(4):
        M = np.zeros((5, 5))
        M[:3, :3], M[:3, 3:] = A * 0.1, B[i] * 0.1
        E = expm(M)
        np.testing.assert_allclose(Ad[i], E[:3, :3], rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(Bd[i], E[:3, 3:], rtol=1e-13, atol=1e-15)
