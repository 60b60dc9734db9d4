"""Motion primitives of the quasi-static plant in closed form: the unicycle arc, the rate-limited
velocity ramp, the box's rotation about its contact point and the angle wrap."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushmpc.plants.quasistatic.kinematics import arc, point_update, ramp, wrap


@pytest.mark.parametrize(("a", "want"), [
    (0.0, 0.0), (math.pi, math.pi), (-math.pi, math.pi), (1.5 * math.pi, -0.5 * math.pi),
    (-1.5 * math.pi, 0.5 * math.pi), (7.0, 7.0 - 2 * math.pi), (-0.3, -0.3)])
def test_wrap_to_the_half_open_interval(a: float, want: float) -> None:
    assert wrap(a) == pytest.approx(want, abs=1e-15)


@pytest.mark.parametrize(("v", "w"), [(0.3, 0.8), (-0.2, 1.5), (0.25, -2.0), (0.0, 1.0),
                                    (0.3, 5.0)])  # the last: a half-angle of exactly 1 rad
def test_arc_is_the_exact_unicycle_motion_about_its_turning_centre(v: float, w: float) -> None:
    x, y, th, t = 1.0, -2.0, 0.7, 0.4
    got = arc(x, y, th, v, w, t)
    want = (x + v / w * (math.sin(th + w * t) - math.sin(th)),
            y - v / w * (math.cos(th + w * t) - math.cos(th)), th + w * t)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-14)


@pytest.mark.parametrize("hh", [0.0, 1e-9, 5e-5, 9.9e-5, 1.01e-4, 3e-4, 0.5])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_arc_chord_is_exact_across_its_small_angle_branch(hh: float, sign: float) -> None:
    """The chord at the mid-angle, 2 (v/ω) sin(ωt/2), to rounding for every half-angle
    (the small-angle series must not be cut short)."""
    v, t, th = 0.4, 0.1, -1.2
    w = sign * 2.0 * hh / t
    x, y, th1 = arc(0.5, 0.25, th, v, w, t)
    chord = v * t if hh == 0.0 else v * t * math.sin(sign * hh) / (sign * hh)
    assert th1 == th + w * t
    assert x == pytest.approx(0.5 + chord * math.cos(th + sign * hh), rel=0, abs=2e-17)
    assert y == pytest.approx(0.25 + chord * math.sin(th + sign * hh), rel=0, abs=2e-17)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_ramp_limits_the_change_and_gives_the_exact_mean(sign: float) -> None:
    rate, dt = 0.3, 0.1
    dmax = rate * dt
    # far from the command: a full ramp, the mean half-way
    assert ramp(0.1 * sign, 0.5 * sign, dmax, rate, dt) == pytest.approx(
        (sign * (0.1 + 0.5 * dmax), sign * (0.1 + dmax)), abs=1e-16)
    assert ramp(0.5 * sign, 0.1 * sign, dmax, rate, dt) == pytest.approx(
        (sign * (0.5 - 0.5 * dmax), sign * (0.5 - dmax)), abs=1e-16)
    # within reach: the command is reached after τ = |Δ|/rate, then held
    cur, cmd = 0.1 * sign, 0.12 * sign
    tau = 0.02 / rate
    mean = ((cur + cmd) / 2 * tau + cmd * (dt - tau)) / dt
    assert ramp(cur, cmd, dmax, rate, dt) == pytest.approx((mean, cmd), abs=1e-16)
    assert ramp(cur, cur, dmax, rate, dt) == (cur, cur)


def rot(a: float) -> np.ndarray:
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


@pytest.mark.parametrize("on_face", [False, True])
@pytest.mark.parametrize(("delta", "slip"), [(0.1, 0.02), (-0.15, -0.03), (0.05, 0.0)])
def test_point_update_rotates_about_the_contact_point_and_slips_along_the_tangent(
        on_face: bool, delta: float, slip: float) -> None:
    p = np.array([0.4, 0.05])
    q = np.array([0.25, -0.1])
    n = np.array([math.cos(0.2), math.sin(0.2)]) if on_face else np.array([1.0, 0.0])
    t = np.array([-n[1], n[0]])
    # a corner slides along the (fixed) bumper face; a bumper end along the box face, which
    # turns with the box
    q1 = q + slip * (rot(delta) @ t if on_face else t)
    px, py, psi = point_update(*p, 0.2, *q, *n, on_face, delta, slip, False)
    np.testing.assert_allclose([px, py], q1 + rot(delta) @ (p - q), atol=1e-15)
    assert psi == pytest.approx(0.2 + delta, abs=1e-15)


@pytest.mark.parametrize("psi0", [0.05, -0.05])
def test_a_rear_face_turning_through_flush_stops_flush(psi0: float) -> None:
    p = np.array([0.4, 0.05])
    q = np.array([0.25, -0.1])
    delta = -2.0 * psi0
    px, py, psi = point_update(*p, psi0, *q, 1.0, 0.0, False, delta, 0.0, True)
    assert psi == 0.0
    np.testing.assert_allclose([px, py], q + rot(-psi0) @ (p - q), atol=1e-15)
    # not the rear face, or not crossing flush, or starting flush: the rotation is not stopped
    for args in ((psi0, delta, False), (psi0, 0.5 * delta, True), (0.0, delta, True)):
        px, py, psi = point_update(*p, args[0], *q, 1.0, 0.0, False, args[1], 0.0, args[2])
        assert psi == pytest.approx(args[0] + args[1], abs=1e-15)
        np.testing.assert_allclose([px, py], q + rot(args[1]) @ (p - q), atol=1e-15)
    # a quarter turn or more in one step is not a face turning flush
    px, py, psi = point_update(*p, psi0, *q, 1.0, 0.0, False, -math.copysign(0.8, psi0), 0.0,
                               True)
    assert psi == pytest.approx(psi0 - math.copysign(0.8, psi0), abs=1e-15)
