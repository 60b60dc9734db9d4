"""The quasi-static contact solution is physical in every field, not only in the object's twist
(which test_quasistatic.py checks against an independent LCP): the reported forces obey Coulomb
friction, produce the reported wrench, the twist follows the limit surface, and the contact
points move as the mode says (together when sticking, apart by the slip when sliding)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushmpc.model.params import ObjectParams, RobotParams
from pushmpc.plants.quasistatic import QuasiStaticPlant
from test_quasistatic import TS, B, H, corner_pose, ls_ratio


def configurations(seed: int, n: int):
    """Aligned (line contact), rotated (corner on the bumper) and bumper-end-on-face poses of
    random boxes, with random robot twists."""
    rng = np.random.default_rng(seed)
    for trial in range(n):
        mu = float(rng.choice([0.0, 0.15, 0.3, 0.6, 1.0, 2.0, 3.0]))
        size = (float(rng.uniform(0.15, 0.6)), float(rng.uniform(0.15, 0.6)))
        obj = ObjectParams(size=size, mu_pusher=mu,
                           pressure="corners" if trial % 4 == 0 else "uniform")
        ha, hc = 0.5 * size[0], 0.5 * size[1]
        kind = trial % 3
        if kind == 0:
            pose = np.array([B + ha, float(rng.uniform(-(H + hc) + 0.02, H + hc - 0.02)), 0.0])
        elif kind == 1:
            pose = corner_pose(float(rng.choice([-1, 1]) * rng.uniform(0.05, 0.7)),
                               float(rng.uniform(-H + 0.01, H - 0.01)), size)
        else:
            side = float(rng.choice([-1, 1]))
            phi = side * float(rng.uniform(0.05, 0.7))
            tau = float(rng.uniform(-hc + 0.01, hc - 0.01))
            e1 = np.array([math.cos(phi), math.sin(phi)])
            e2 = np.array([-math.sin(phi), math.cos(phi)])
            centre = np.array([B, side * H]) + ha * e1 - tau * e2
            pose = np.array([centre[0], centre[1], phi])
        for _ in range(4):
            yield obj, pose, float(rng.uniform(-0.1, 0.4)), float(rng.uniform(-1.5, 1.5))


def cross(r: np.ndarray, f: np.ndarray) -> float:
    return float(r[0] * f[1] - r[1] * f[0])


def test_every_field_of_the_contact_solution_is_physical() -> None:
    modes = set()
    for obj, pose, v, w in configurations(7, 150):
        plant = QuasiStaticPlant(RobotParams(), obj, TS)
        plant.reset([0, 0, 0], pose)
        st = plant.instantaneous(v, w)
        modes.add(st.mode)
        k = ls_ratio(obj)
        c = st.object_pose[:2]
        scale = abs(v) + abs(w)
        if st.mode == "separated":
            assert len(st.points) == len(st.forces) == 0
            np.testing.assert_array_equal(st.object_twist, 0.0)
            np.testing.assert_array_equal(st.wrench, 0.0)
            assert st.slip == 0.0
            continue
        npts = 2 if st.mode.startswith("line") else 1
        assert len(st.points) == len(st.forces) == len(st.normals) == npts
        # the wrench is the sum of the forces and their moments about the box centre
        F = st.forces.sum(axis=0)
        tau = sum(cross(q - c, f) for q, f in zip(st.points, st.forces, strict=True))
        np.testing.assert_allclose(st.wrench, [F[0], F[1], tau],
                                   atol=1e-9 * np.abs(st.wrench).max())
        # on the limit surface, the twist parallel to H w (maximal dissipation)
        hw = np.array([F[0], F[1], k * tau])
        assert math.sqrt(F @ F + k * tau * tau) == pytest.approx(plant.limit_surface.f_max,
                                                                 rel=1e-9)
        V = st.object_twist
        assert np.linalg.norm(np.cross(V, hw)) <= 1e-9 * np.linalg.norm(V) * np.linalg.norm(hw)
        assert V @ hw > 0.0
        for q, n, f in zip(st.points, st.normals, st.forces, strict=True):
            t = np.array([-n[1], n[0]])
            ln, lt = f @ n, f @ t
            assert ln >= -1e-9 * plant.limit_surface.f_max          # pushes, never pulls
            assert abs(lt) <= obj.mu_pusher * ln + 1e-9 * plant.limit_surface.f_max
            box = V[:2] + V[2] * np.array([-(q[1] - c[1]), q[0] - c[0]])
            bumper = np.array([v - w * q[1], w * q[0]])
            assert n @ (box - bumper) == pytest.approx(0.0, abs=1e-9 * scale)  # in contact
            rel = t @ (box - bumper)
            if "stick" in st.mode:
                assert rel == pytest.approx(0.0, abs=1e-9 * scale)
                assert st.slip == 0.0
            else:  # sliding: on the cone's edge, opposing the slip, which is the reported one
                assert rel == pytest.approx(st.slip, abs=1e-9 * scale)
                assert abs(lt) == pytest.approx(obj.mu_pusher * ln, abs=1e-9 * ln + 1e-12)
                if obj.mu_pusher > 0.0 and abs(st.slip) > 1e-9:
                    assert lt * st.slip <= 0.0
                assert (st.slip > 0.0) == st.mode.endswith("+") or st.slip == 0.0
        if st.mode == "line-stick":
            (l1n, l1t), (l2n, l2t) = (f @ np.array([[1.0, 0.0], [0.0, 1.0]]).T
                                      for f in st.forces)
            # the indeterminate tangential split is proportional to the normal forces
            assert l1t * l2n == pytest.approx(l2t * l1n, abs=1e-9 * plant.limit_surface.f_max ** 2)
    assert modes == {"separated", "line-stick", "line-slide+", "line-slide-", "point-stick",
                     "point-slide+", "point-slide-"}


def test_a_box_at_a_gap_has_no_contact_candidates() -> None:
    plant = QuasiStaticPlant(RobotParams(), ObjectParams(), TS)
    plant.reset([0, 0, 0], [B + 0.15 + 0.01, 0.02, 0.0])
    st = plant.instantaneous(0.2, 0.3)
    assert st.mode == "separated" and st.candidates.shape == (0, 2) and st.slip == 0.0
