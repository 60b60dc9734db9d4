"""``tracking_error`` between one state and a batch, either way round, and between batches of
any leading shape: every element is the error of the paper's eq. (errordef) for that pair,
``(R(θ_d)ᵀ(p − p_d), wrap(θ − θ_d), v − v_d, ω − ω_d)``, computed here one pair at a time with
scalar math, and the result has the broadcast shape with the error on the last axis."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushmpc.model.robot import tracking_error


def _pair_error(xi, xd) -> list[float]:
    """One pair, written out: rotate the position difference into the reference frame."""
    x, y, th, v, w = (float(c) for c in xi)
    xr, yr, thr, vr, wr = (float(c) for c in xd)
    dth = math.atan2(math.sin(th - thr), math.cos(th - thr))  # in [−π, π]
    return [math.cos(thr) * (x - xr) + math.sin(thr) * (y - yr),
            -math.sin(thr) * (x - xr) + math.cos(thr) * (y - yr), dth, v - vr, w - wr]


def _states(rng, *shape):
    s = rng.normal(size=(*shape, 5))
    s[..., 2] = rng.uniform(-3.0, 3.0, size=shape) * 2.0  # headings beyond ±π: wrapped
    return s


@pytest.mark.parametrize("n", [1, 3, 7])
def test_one_state_against_a_batch_of_references(n):
    rng = np.random.default_rng(n)
    xi, xd = _states(rng), _states(rng, n)
    e = tracking_error(xi, xd)
    assert e.shape == (n, 5)
    np.testing.assert_allclose(e, [_pair_error(xi, r) for r in xd], rtol=0, atol=1e-12)


@pytest.mark.parametrize("n", [1, 3, 7])
def test_a_batch_of_states_against_one_reference(n):
    rng = np.random.default_rng(10 + n)
    xi, xd = _states(rng, n), _states(rng)
    e = tracking_error(xi, xd)
    assert e.shape == (n, 5)
    np.testing.assert_allclose(e, [_pair_error(s, xd) for s in xi], rtol=0, atol=1e-12)


@pytest.mark.parametrize("shape", [(2, 3), (3, 4), (4, 2, 3)])
def test_batches_of_any_leading_shape_keep_the_error_on_the_last_axis(shape):
    rng = np.random.default_rng(len(shape))
    xi, xd = _states(rng, *shape), _states(rng, *shape)
    e = tracking_error(xi, xd)
    assert e.shape == (*shape, 5)
    for idx in np.ndindex(*shape):
        np.testing.assert_allclose(e[idx], _pair_error(xi[idx], xd[idx]), rtol=0, atol=1e-12)
    # broadcasting one reference row over the first axis
    e2 = tracking_error(xi, xd[:1])
    assert e2.shape == (*shape, 5)
    for idx in np.ndindex(*shape):
        ref_idx = (0, *idx[1:])
        np.testing.assert_allclose(e2[idx], _pair_error(xi[idx], xd[ref_idx]), rtol=0,
                                   atol=1e-12)


def test_one_pair_and_its_signs():
    # both signs of each component, heading differences across ±π
    for sign in (1.0, -1.0):
        xi = np.array([1.0 * sign, 2.0, 3.0 * sign, 0.5, -0.2 * sign])
        xd = np.array([0.5, -1.0 * sign, -3.0 * sign, 0.1 * sign, 0.3])
        e = tracking_error(xi, xd)
        assert e.shape == (5,)
        np.testing.assert_allclose(e, _pair_error(xi, xd), rtol=0, atol=1e-12)
        assert abs(e[2]) < 0.3  # 6 rad apart is 2π − 6 ≈ 0.28 rad the short way
