"""The sensing channel, the shove schedule and the fault injector draw by draw (mutation testing
of :mod:`pushmpc.uncertainty`).

The statistical tests in ``test_uncertainty.py`` cannot see a noise term added with the wrong
sign, two coordinates sharing one draw, or an extra draw shifting the stream; here an independent
generator with the same seed replays the documented draws (per instant: six normals — robot x, y,
θ, package x, y, θ — then one uniform) and each delivered value is checked to the last bit.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushmpc.interfaces import Measurement
from pushmpc.model.robot import wrap_angle
from pushmpc.uncertainty import (
    Disturbance,
    DisturbanceSchedule,
    MeasurementChannel,
    QPFaultInjector,
    SensingSettings,
    random_streams,
)


def _truth(k: int) -> Measurement:
    """Off-centre poses with headings near ±π (so the wrap is exercised both ways); integer
    positions on even instants (a channel must not compute in the caller's dtype)."""
    if k % 2 == 0:
        robot, obj, vel = [k, -2 * k, 3], [1 + k, 2, -3], [1, -k]
    else:
        robot, obj = [0.3 * k, -0.7, -math.pi + 1e-3], [1.1, 0.05 * k, math.pi - 1e-3]
        vel = [0.2, -0.1 * k]
    return Measurement(t=0.1 * k, robot_pose=robot, robot_velocity=vel,
                       object_pose=obj)  # type: ignore[arg-type]


@pytest.mark.parametrize(("sig_p", "sig_h_deg"), [(0.02, 3.0), (0.0, 3.0), (0.02, 0.0)])
def test_noise_is_the_documented_draws_bit_for_bit(sig_p: float, sig_h_deg: float) -> None:
    ch = MeasurementChannel(SensingSettings(position_noise=sig_p, heading_noise_deg=sig_h_deg),
                            random_streams(7)[0])
    oracle = random_streams(7)[0]
    sig_h = math.radians(sig_h_deg)
    for k in range(40):
        true = _truth(k)
        n = oracle.standard_normal(6)
        oracle.random()  # the dropout draw, made whatever the settings
        r = np.array(true.robot_pose, float)
        o = np.array(true.object_pose, float)
        want_r = [r[0] + sig_p * n[0], r[1] + sig_p * n[1],
                  wrap_angle(r[2] + sig_h * n[2]) if sig_h else r[2]]
        want_o = [o[0] + sig_p * n[3], o[1] + sig_p * n[4],
                  wrap_angle(o[2] + sig_h * n[5]) if sig_h else o[2]]
        got = ch(true)
        assert got.t == true.t
        assert np.array_equal(got.robot_pose, want_r), k
        assert np.array_equal(got.object_pose, want_o), k
        assert np.array_equal(got.robot_velocity, np.array(true.robot_velocity, float))
        assert got.robot_pose.dtype == got.object_pose.dtype == got.robot_velocity.dtype \
            == np.float64
        assert np.all(np.abs([got.robot_pose[2], got.object_pose[2]]) <= math.pi)


def test_age_is_zero_before_the_first_sample() -> None:
    ch = MeasurementChannel(SensingSettings(delay_steps=2, dropout=0.5), random_streams(0)[0])
    assert ch.age == 0
    for k in range(6):
        ch(_truth(k))
    ch.reset()
    assert ch.age == 0 and ch.dropped == 0
    first = ch(_truth(3))  # instant 0 again: its own sample, whatever the delay
    assert np.array_equal(first.object_pose, np.array(_truth(3).object_pose, float))
    assert ch.age == 0


@pytest.mark.parametrize("delay", [0, 2])
def test_dropout_counts_every_lost_arrival_from_the_oracles_uniforms(delay: int) -> None:
    """A sample is lost when its instant's uniform is below ``dropout``, from instant ``delay``
    on (before it only the first sample is known, and that one is never lost)."""
    rate = 0.4
    ch = MeasurementChannel(SensingSettings(dropout=rate, delay_steps=delay),
                            random_streams(3)[0])
    oracle = random_streams(3)[0]
    held, lost_count = 0, 0
    for k in range(60):
        oracle.standard_normal(6)
        lost = oracle.random() < rate
        if k >= delay and k > 0:
            if lost:
                lost_count += 1
            else:
                held = k - delay
        elif k == delay == 0:
            held = 0
        got = ch(_truth(k))
        want = _truth(held)
        assert np.array_equal(got.object_pose, np.array(want.object_pose, float)), k
        assert np.array_equal(got.robot_velocity, np.array(want.robot_velocity, float)), k
        assert ch.age == k - held and ch.dropped == lost_count, k
    assert 10 < lost_count < 40


class _Plant:
    """Records the shoves; its clock is the measurement's."""

    name = "recorder"

    def __init__(self) -> None:
        self.shoves: list[tuple[float, tuple[float, ...]]] = []
        self.t = 0.0

    def displace_object(self, delta) -> Measurement:
        self.shoves.append((self.t, tuple(np.asarray(delta).tolist())))
        return Measurement(t=self.t, robot_pose=np.zeros(3), robot_velocity=np.zeros(2),
                           object_pose=np.asarray(delta, float))


def _m(t: float) -> Measurement:
    return Measurement(t=t, robot_pose=np.zeros(3), robot_velocity=np.zeros(2),
                       object_pose=np.zeros(3))


def test_shoves_in_any_order_each_once_at_the_first_instant_at_or_after_its_time() -> None:
    given = [Disturbance(time=0.3, object_shift=(0.0, 0.03, 0.0)),        # exactly an instant
             Disturbance(time=0.05, object_shift=(0.01, 0.0, 0.0)),       # between instants
             Disturbance(time=0.3, object_shift=(0.0, 0.0, -0.1)),        # the same instant
             Disturbance(time=0.72, object_shift=(-0.02, 0.0, 0.0))]
    sched = DisturbanceSchedule(given)
    plant = _Plant()
    out = []
    for k in range(12):
        plant.t = round(0.1 * k, 10)
        out.append(sched.apply(plant, _m(plant.t)))
    assert plant.shoves == [(0.1, (0.01, 0.0, 0.0)), (0.3, (0.0, 0.03, 0.0)),
                            (0.3, (0.0, 0.0, -0.1)), (0.8, (-0.02, 0.0, 0.0))]
    assert [(t, d.time) for t, d in sched.applied] == [(0.1, 0.05), (0.3, 0.3), (0.3, 0.3),
                                                       (0.8, 0.72)]
    assert np.array_equal(out[3].object_pose, [0.0, 0.0, -0.1])  # the last shove's measurement
    assert np.array_equal(out[4].object_pose, np.zeros(3))       # no shove: passed through
    sched.reset()
    plant.shoves.clear()
    sched.apply(plant, _m(1.0))  # after a reset, everything due is applied again, in order
    assert [s[1] for s in plant.shoves] == [(0.01, 0.0, 0.0), (0.0, 0.03, 0.0),
                                            (0.0, 0.0, -0.1), (-0.02, 0.0, 0.0)]


def test_a_plant_that_cannot_be_shoved_is_named() -> None:
    class Fixed:
        name = "my-robot"

    class Nameless:
        pass

    sched = DisturbanceSchedule([Disturbance(time=0.0, object_shift=(0.01, 0.0, 0.0))])
    with pytest.raises(TypeError, match=r"^plant 'my-robot' has no displace_object\(\): it "
                                        r"cannot take \[\[disturbances\]\]$"):
        sched.apply(Fixed(), _m(0.0))
    with pytest.raises(TypeError, match=r"^plant <.*Nameless object at 0x[0-9a-f]+> has no"):
        sched.apply(Nameless(), _m(0.0))


def test_fault_injector_counts_and_follows_the_oracles_uniforms() -> None:
    for rate in (0.0, 0.25, 1.0):  # both ends of [0, 1] are allowed
        inj = QPFaultInjector(rate, random_streams(9)[1])
        oracle = random_streams(9)[1]
        hits = [inj() for _ in range(200)]
        assert hits == [bool(oracle.random() < rate) for _ in range(200)]
        assert inj.calls == 200 and inj.injected == sum(hits)
    for bad in (-1e-12, 1.0 + 1e-12, math.nan):
        with pytest.raises(ValueError, match=r"rate must be in \[0, 1\]"):
            QPFaultInjector(bad, random_streams(9)[1])
