"""Corner events of the quasi-static plant: how a point contact continues past a corner.

When a box corner sliding along the bumper reaches a bumper end, or a bumper end sliding along a
box face reaches the face's corner, the contact continues on the other kind of feature
(``contact.continuation``) if the motion keeps it there (``modes.continues``). The expected
manifolds are built here from the box's corners (``geometry.box_corners``) and the rule stated
in the plant's documentation, independently of the plant's sign bookkeeping.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushmpc.geometry import box_corners
from pushmpc.plants.quasistatic.contact import (
    M_NPTS,
    M_NX,
    M_NY,
    M_ON_FACE1,
    M_ON_FACE2,
    M_Q1X,
    M_Q1Y,
    M_Q2X,
    M_Q2Y,
    M_REAR,
    M_SEP,
    Event,
    continuation,
)
from pushmpc.plants.quasistatic.modes import (
    LINE_SLIDE_P,
    LINE_STICK,
    POINT_SLIDE_N,
    POINT_SLIDE_P,
    POINT_STICK,
    SEPARATED,
    continues,
)

B, H = 0.25, 0.2            # bumper face x and half-width [m]
PSIS = [-0.7, -0.3, -0.05, 0.05, 0.3, 0.7]
SIZES = [(0.3, 0.2), (0.2, 0.6)]  # (length along e1, width); the second much wider than long


def local(size: tuple[float, float]) -> np.ndarray:
    L, W = size
    return 0.5 * np.array([[-L, -W], [L, -W], [L, W], [-L, W]])   # box_corners' order


def placed(psi: float, k: int, q: tuple[float, float], size=SIZES[0]) -> np.ndarray:
    """Centre (robot frame) of the box at angle psi whose corner k is at q."""
    c, s = math.cos(psi), math.sin(psi)
    return np.asarray(q) - np.array([[c, -s], [s, c]]) @ local(size)[k]


def expected_face_continuation(psi: float, k: int, q: tuple[float, float], size
                               ) -> tuple[np.ndarray, bool, float]:
    """A corner reached the bumper end q: the bumper end continues on the box face through that
    corner that runs inward along the bumper (towards y = 0). Returns the normal (force on the
    box: into it, perpendicular to the face), whether that face is the rear face, and the
    corner's coordinate along the tangent t = (−n_y, n_x) from the box centre."""
    L, W = size
    LOCAL = local(size)
    centre = placed(psi, k, q, size)
    corners = box_corners([centre[0], centre[1], psi], L, W)
    inward = -math.copysign(1.0, q[1])
    best = None
    for nb in ((k - 1) % 4, (k + 1) % 4):
        d = corners[nb] - corners[k]
        d = d / np.linalg.norm(d)
        score = inward * d[1]
        if best is None or score > best[0]:
            best = (score, nb, d)
    _, nb, d = best
    n = np.array([-d[1], d[0]])
    mid = 0.5 * (corners[k] + corners[nb])
    if n @ (centre - mid) < 0.0:
        n = -n
    rear = bool(LOCAL[k][0] < 0.0 and LOCAL[nb][0] < 0.0)
    t = np.array([-n[1], n[0]])
    return n, rear, float(t @ (np.asarray(q) - centre))


@pytest.mark.parametrize("size", SIZES)
@pytest.mark.parametrize("qy", [H, -H])
@pytest.mark.parametrize("k", range(4))
@pytest.mark.parametrize("psi", PSIS)
def test_a_corner_at_a_bumper_end_continues_on_the_inward_face(psi: float, k: int, qy: float,
                                                               size: tuple) -> None:
    L, W = size
    q = (B, qy)
    centre = placed(psi, k, q, size)
    cont = continuation(Event(False, *q), centre[0], centre[1], math.cos(psi), math.sin(psi))
    man = cont.manifold
    n, rear, sigma = expected_face_continuation(psi, k, q, size)
    assert man[M_SEP] == 0.0 and man[M_NPTS] == 1
    assert (man[M_Q1X], man[M_Q1Y]) == q
    assert man[M_ON_FACE1] is True and man[M_ON_FACE2] is False    # a bumper end on a face
    np.testing.assert_allclose([man[M_NX], man[M_NY]], n, atol=1e-12)
    assert man[M_REAR] is rear
    assert (man[M_Q2X], man[M_Q2Y]) == (0.0, 0.0)
    assert cont.sigma == pytest.approx(sigma, abs=1e-12)
    # the corner is an end of that face: half its length from the face's centre line
    assert abs(cont.sigma) == pytest.approx(0.5 * (W if abs(n @ [math.cos(psi),
                                                                 math.sin(psi)]) > 0.5 else L))


@pytest.mark.parametrize("size", SIZES)
@pytest.mark.parametrize("qy", [H, -H])
@pytest.mark.parametrize("k", range(4))
@pytest.mark.parametrize("psi", PSIS)
def test_a_bumper_end_at_a_corner_continues_as_the_corner_on_the_bumper(psi: float, k: int,
                                                                        qy: float,
                                                                        size: tuple) -> None:
    q = (B, qy)
    centre = placed(psi, k, q, size)
    cont = continuation(Event(True, *q), centre[0], centre[1], math.cos(psi), math.sin(psi))
    man = cont.manifold
    assert man[M_SEP] == 0.0 and man[M_NPTS] == 1
    assert (man[M_NX], man[M_NY]) == (1.0, 0.0)                 # the bumper face's normal
    assert (man[M_Q1X], man[M_Q1Y]) == q
    assert man[M_ON_FACE1] is False and man[M_ON_FACE2] is False  # a box corner on the bumper
    assert man[M_REAR] is bool(local(size)[k][0] < 0.0)           # a corner of the rear face
    assert (man[M_Q2X], man[M_Q2Y]) == (0.0, 0.0)
    assert cont.sigma == qy


def result(mode: int, slip: float) -> tuple:
    return (mode, 0, 0.0, 0.0, 0.0, slip, 0.0, 0.0, 0.0, 0.0, 0.0)


@pytest.mark.parametrize("qy", [H, -H])
def test_a_corner_on_the_bumper_continues_only_sliding_inward_or_sticking(qy: float) -> None:
    centre = placed(0.3, 0, (B, qy))
    cont = continuation(Event(True, B, qy), centre[0], centre[1], math.cos(0.3), math.sin(0.3))
    inward = -math.copysign(1.0, qy)
    for mode in (POINT_SLIDE_P, POINT_SLIDE_N):
        assert continues(result(mode, 0.05 * inward), cont)       # back onto the bumper
        assert not continues(result(mode, -0.05 * inward), cont)  # off its end
        assert not continues(result(mode, 0.0), cont)             # not moving inward
    assert continues(result(POINT_STICK, -0.05 * inward), cont)
    for mode in (SEPARATED, LINE_STICK, LINE_SLIDE_P):
        assert not continues(result(mode, 0.05 * inward), cont)


@pytest.mark.parametrize("qy", [H, -H])
def test_a_bumper_end_on_a_face_continues_only_moving_towards_the_face_centre(qy: float) -> None:
    psi, k = 0.3, 3
    centre = placed(psi, k, (B, qy))
    cont = continuation(Event(False, B, qy), centre[0], centre[1], math.cos(psi), math.sin(psi))
    towards = math.copysign(1.0, cont.sigma)  # the slip sign moving onto the face
    for mode in (POINT_SLIDE_P, POINT_SLIDE_N):
        assert continues(result(mode, 0.05 * towards), cont)
        assert not continues(result(mode, -0.05 * towards), cont)
        assert not continues(result(mode, 0.0), cont)
    assert continues(result(POINT_STICK, 0.0), cont)
    assert not continues(result(SEPARATED, 0.05 * towards), cont)
