"""The contact manifold when a bumper end touches a box's side face or its front face (a box
beside the bumper), field by field against the geometry."""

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
    manifold,
)

B, H = 0.25, 0.2
HA, HC = 0.15, 0.1


def axes(psi: float) -> tuple[np.ndarray, np.ndarray]:
    return (np.array([math.cos(psi), math.sin(psi)]), np.array([-math.sin(psi), math.cos(psi)]))


def check(m: tuple, point: tuple, normal: np.ndarray) -> None:
    assert m[M_SEP] == pytest.approx(0.0, abs=1e-15) and m[M_NPTS] == 1
    assert (m[M_Q1X], m[M_Q1Y]) == point
    np.testing.assert_allclose([m[M_NX], m[M_NY]], normal, atol=1e-15)
    assert (m[M_Q2X], m[M_Q2Y]) == (0.0, 0.0)
    assert m[M_REAR] is False                      # not the face that can turn flush
    assert m[M_ON_FACE1] is True and m[M_ON_FACE2] is False   # a bumper end on a face


@pytest.mark.parametrize("psi", [0.1, -0.1, 0.5])
@pytest.mark.parametrize("side", [1.0, -1.0])
def test_a_bumper_end_on_a_side_face_pushes_the_box_sideways(psi: float, side: float) -> None:
    """The box beside the bumper, its side face through the bumper end (b, ±h): the force is
    along that face's inward normal, ±e2."""
    e1, e2 = axes(psi)
    end = (B, side * H)
    centre = np.array(end) + side * HC * e2 + 0.02 * e1
    check(manifold(*centre, math.cos(psi), math.sin(psi), HA, HC, B, H), end, side * e2)


@pytest.mark.parametrize("psi", [0.3, -0.3])
def test_a_bumper_end_on_the_front_face_pushes_the_box_back(psi: float) -> None:
    """The box behind the bumper end, beside the bumper, its front face (+e1) through the
    end: the force is along −e1."""
    e1, e2 = axes(psi)
    side = -math.copysign(1.0, psi)
    end = (B, side * H)
    centre = np.array(end) - HA * e1 + side * 0.03 * e2
    check(manifold(*centre, math.cos(psi), math.sin(psi), HA, HC, B, H), end, -e1)
