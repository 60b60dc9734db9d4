"""The contact manifold (``contact.manifold``, separating-axis test bumper vs box) field by field
against the geometry of each contact feature: a line contact on the overlap, the degenerate
one-point overlap, a corner on the bumper, a bumper end on the rear face, a gap, a box behind."""

from __future__ import annotations

import math

import numpy as np
import pytest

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
    NO_CONTACT,
    manifold,
)

B, H = 0.25, 0.2
HA, HC = 0.15, 0.1


def man(px: float, py: float, psi: float = 0.0) -> tuple:
    return manifold(px, py, math.cos(psi), math.sin(psi), HA, HC, B, H)


@pytest.mark.parametrize("py", [0.0, 0.07, -0.07, 0.25, -0.25])
def test_an_aligned_box_touches_along_the_overlap(py: float) -> None:
    m = man(B + HA, py)
    lo, hi = max(py - HC, -H), min(py + HC, H)
    assert m[M_SEP] == 0.0 and m[M_NPTS] == 2
    assert (m[M_NX], m[M_NY]) == (1.0, 0.0)
    assert (m[M_Q1X], m[M_Q1Y], m[M_Q2X], m[M_Q2Y]) == pytest.approx((B, lo, B, hi), abs=1e-15)
    assert m[M_REAR] is True
    # an overlap end at a bumper end, not at a box corner, is a bumper end on the face
    assert m[M_ON_FACE1] is (lo == -H) and m[M_ON_FACE2] is (hi == H)


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_an_aligned_box_overlapping_the_bumper_in_one_point(side: float) -> None:
    """The box's face overlaps the bumper by 0.1 pm at its end: one contact point there (the
    overlap's middle), a box corner at the bumper end."""
    m = man(B + HA, side * (H + HC - 1e-13))
    assert m[M_SEP] == 0.0 and m[M_NPTS] == 1
    assert (m[M_NX], m[M_NY]) == (1.0, 0.0)
    assert (m[M_Q1X], m[M_Q1Y]) == pytest.approx((B, side * (H - 5e-14)), abs=1e-16)
    assert (m[M_Q2X], m[M_Q2Y]) == (B, 0.0)
    assert m[M_REAR] is True and m[M_ON_FACE2] is False
    assert m[M_ON_FACE1] is False  # a corner on the bumper end: not on a face's interior


@pytest.mark.parametrize("psi", [0.3, -0.3, 0.6, -0.05])
def test_a_rotated_box_touches_with_its_rearmost_corner(psi: float) -> None:
    c = 0.05  # where the corner touches the bumper
    sg = math.copysign(1.0, psi)
    e1 = np.array([math.cos(psi), math.sin(psi)])
    e2 = np.array([-math.sin(psi), math.cos(psi)])
    centre = np.array([B, c]) + HA * e1 - sg * HC * e2
    m = man(*centre, psi)
    assert m[M_SEP] == pytest.approx(0.0, abs=1e-15) and m[M_NPTS] == 1
    assert (m[M_NX], m[M_NY]) == (1.0, 0.0)
    assert (m[M_Q1X], m[M_Q1Y]) == pytest.approx((B, c), abs=1e-15)
    assert (m[M_Q2X], m[M_Q2Y]) == (0.0, 0.0)
    assert m[M_REAR] is True and m[M_ON_FACE1] is False and m[M_ON_FACE2] is False


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_a_bumper_end_on_the_rear_face(side: float) -> None:
    psi = side * 0.4
    e1 = np.array([math.cos(psi), math.sin(psi)])
    e2 = np.array([-math.sin(psi), math.cos(psi)])
    centre = np.array([B, side * H]) + HA * e1 - 0.03 * e2
    m = man(*centre, psi)
    assert m[M_SEP] == pytest.approx(0.0, abs=1e-15) and m[M_NPTS] == 1
    np.testing.assert_allclose([m[M_NX], m[M_NY]], e1, atol=1e-15)   # force along the face normal
    assert (m[M_Q1X], m[M_Q1Y]) == (B, side * H)
    assert (m[M_Q2X], m[M_Q2Y]) == (0.0, 0.0)
    assert m[M_REAR] is True and m[M_ON_FACE1] is True and m[M_ON_FACE2] is False


@pytest.mark.parametrize("gap", [1e-3, 0.2])
def test_a_box_ahead_of_the_bumper_has_its_gap_and_no_contact(gap: float) -> None:
    for psi in (0.0, 0.3):
        reach = HA * math.cos(psi) + HC * abs(math.sin(psi))
        m = man(B + reach + gap, 0.02, psi)
        assert m[M_SEP] == pytest.approx(gap, abs=1e-15) and m[M_NPTS] == 0
        assert m[1:] == (0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False, False, False)


def test_a_box_behind_the_bumper_face_is_not_in_contact() -> None:
    assert man(B - HA - 0.01, 0.0) == NO_CONTACT
    assert man(0.0, 0.0, 0.2) == NO_CONTACT
