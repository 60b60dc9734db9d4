"""The MuJoCo package slides like the pressure distribution it claims (issue 13).

Small-size run of the validation of ``benchmarks/bench_support_model.py``: the plant's floor
friction against an independent quadrature of the exact Coulomb law (``support_validation``):
held twists over 16 directions at 0.01, 0.05 and 0.2 m/s, constant-wrench slides at 1.1× and
1.5× the limit, breakaway and creep, for every distribution. The issue's targets: direction
error median ≤ 1°, max ≤ 4°; magnitude within 2 %; slides within 2 % (median) and 5 % (max) of
the corners' travel; breakaway within 0.5 %; creep ≤ 0.2 mm in 3 s at 0.8×.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushmpc.model.limit_surface import LimitSurface
from pushmpc.model.params import ObjectParams
from support_validation import (
    ExactLaw,
    Package,
    breakaway,
    corners_of,
    exact_slide,
    force_through,
    held_twist,
    moves,
    mujoco_slide,
    twist_directions,
)

DISTRIBUTIONS = {
    "uniform": ObjectParams(),
    "corners": ObjectParams(pressure="corners", size=(0.4, 0.3), mass=3.0),
    "com_offset": ObjectParams(com_offset=(0.03, -0.02)),
    "pressure_grid": ObjectParams(
        pressure_grid=((1.0, 2.0, 1.5), (0.5, 1.0, 2.0), (1.0, 0.2, 0.8), (1.5, 1.0, 1.0))),
}
NAMES = list(DISTRIBUTIONS)


@pytest.fixture(scope="module")
def setups() -> dict[str, tuple[ObjectParams, ExactLaw, Package]]:
    return {name: (obj, ExactLaw.of(obj, 150), Package.of(obj))
            for name, obj in DISTRIBUTIONS.items()}


def _held(law: ExactLaw, pkg: Package, obj: ObjectParams, n: int = 16,
          yaw: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    errs, mags = [], []
    for v in (0.01, 0.05, 0.2):
        res = [held_twist(pkg, s * v, yaw=yaw) for s in twist_directions(n, obj)]
        e, m = law.compare(np.array([r[0] for r in res]), np.array([r[1] for r in res]))
        errs.append(e)
        mags.append(m)
    return np.concatenate(errs), np.concatenate(mags)


@pytest.mark.parametrize("name", NAMES)
def test_held_twist_follows_the_exact_law(name: str, setups) -> None:
    obj, law, pkg = setups[name]
    err, mag = _held(law, pkg, obj, yaw=0.0 if name != "uniform" else 0.7)
    assert np.median(err) <= 1.0 and err.max() <= 4.0, (np.median(err), err.max())
    assert np.abs(mag - 1.0).max() <= 0.02, (mag.min(), mag.max())


def test_the_harness_detects_a_wrong_law(setups) -> None:
    """Negative controls: the uniform plant measured against the off-centre law, and the
    controller's ellipsoid against the uniform law, are both far outside the targets."""
    obj, _, pkg = setups["uniform"]
    wrong = ExactLaw.of(ObjectParams(com_offset=(0.03, -0.02)), 150)
    err, _ = _held(wrong, pkg, obj, n=8)
    assert np.median(err) > 2.0
    law = setups["uniform"][1]
    ls = LimitSurface.for_object(obj)
    dirs = twist_directions(64, obj)
    ellipsoid = -np.stack([ls.f_max**2 * dirs[:, 0], ls.f_max**2 * dirs[:, 1],
                           ls.m_max**2 * dirs[:, 2]], axis=1)
    e, _ = law.compare(ellipsoid, dirs)
    assert np.median(e) > 3.0 and e.max() > 8.0


@pytest.mark.parametrize("name", NAMES)
def test_constant_wrench_slides(name: str, setups) -> None:
    """From three twists (one near pure rotation) at 0.05 m/s, 0.4 s under 1.1× and 1.5× their
    limit wrench: the corners end within 2 % (median) / 5 % (max) of their travel from where
    the exact law takes them."""
    obj, _, pkg = setups[name]
    law = ExactLaw.of(obj, 100)
    body = pkg.plant.geometry.package_body
    inertia, com = float(pkg.m.body_inertia[body][2]), pkg.m.body_ipos[body][:2].copy()
    dirs = twist_directions(16, obj)[[0, 5, 10]]
    errs = []
    for k in (1.1, 1.5):
        for s in dirs:
            tw0 = s * 0.05
            wrench = -k * law.wrench(tw0)
            exact = corners_of(exact_slide(law, obj, inertia, com, tw0, wrench, 0.4, h=2e-4),
                               obj)
            sim = corners_of(mujoco_slide(pkg, tw0, wrench, 0.4), obj)
            travel = np.hypot(*(exact - corners_of(np.zeros(3), obj)).T).max()
            assert travel > 0.01
            errs.append(np.hypot(*(sim - exact).T).max() / travel)
    assert np.median(errs) <= 0.02 and max(errs) <= 0.05, errs


@pytest.mark.parametrize("name", NAMES)
def test_breakaway_and_creep(name: str, setups) -> None:
    """Force through the centre of pressure at μ m g, couple at the exact pure-couple torque,
    both within 0.5 %; under 0.8× either the corners move less than 0.2 mm in 3 s."""
    _, law, pkg = setups[name]
    cop = law.cop
    force = force_through(cop, math.pi / 7, law.f_max)
    couple = np.array([0.0, 0.0, law.m_max])
    for load in (force, couple):
        assert abs(breakaway(pkg, load, lo=0.99, hi=1.01, iters=5) - 1.0) <= 0.005
        assert moves(pkg, 0.8 * load, T=3.0)[1] <= 2e-4
    # and they do slide just above: 1.01× moves the package by millimetres in a second
    assert moves(pkg, 1.01 * couple, T=1.0)[1] > 1e-3
