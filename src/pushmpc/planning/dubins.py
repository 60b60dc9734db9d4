"""Dubins paths: shortest forward paths of bounded curvature between two poses, vectorised.

A push on one face is a forward-only path of the robot's axle whose turning radius is at least
that face's sticking limit (:func:`~pushmpc.planning.pushes.min_push_arc_radius`): the shortest
such path between two poses is a Dubins path (Dubins 1957), one of the six words ``LSL``,
``RSR``, ``LSR``, ``RSL``, ``RLR``, ``LRL`` of arcs (L, R) of radius ``r`` and straights (S).
The formulas are the standard closed forms in the normalised frame (Shkel & Lumelsky,
"Classification of the Dubins set", Robotics and Autonomous Systems 2001; LaValle, *Planning
Algorithms* §15.3.1): with ``d = |q1 − q0| / r`` and the headings ``a``, ``b`` measured from the
line joining the two positions, each word's three normalised lengths ``(t, p, q)`` (arc angles
in radians, the middle straight in units of ``r``) follow in closed form, or the word does not
exist. Every function works on arrays of pose pairs at once (the planner evaluates thousands).

Arc angles within ``1e-9`` rad of a full turn are set to zero: round-off would otherwise turn a
straight push into a 2π loop.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["WORDS", "dubins_words", "path_poses", "word_pieces"]

#: The six Dubins words, in the order of the columns of :func:`dubins_words`.
WORDS: tuple[str, ...] = ("LSL", "RSR", "LSR", "RSL", "RLR", "LRL")

_TWO_PI = 2.0 * math.pi
_SNAP = 1e-9
_TOL = 1e-9  # round-off allowed in the existence tests (tangent and touching circles)


def _mod2pi(x: NDArray[np.float64]) -> NDArray[np.float64]:
    y = np.mod(x, _TWO_PI)
    return np.where((y < _SNAP) | (y > _TWO_PI - _SNAP), 0.0, y)


def dubins_words(q0: ArrayLike, q1: ArrayLike,
                 r: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Lengths of the six Dubins words from poses ``q0`` to ``q1`` (…, 3), turning radius ``r``.

    Returns ``(length, pieces)``: ``length`` (…, 6) [m], ``inf`` where a word does not exist,
    and ``pieces`` (…, 6, 3), the normalised ``(t, p, q)`` of each word (NaN where it does not
    exist). Column ``i`` is :data:`WORDS` ``[i]``; the shortest path is the row minimum.
    """
    a0 = np.asarray(q0, dtype=float)
    a1 = np.asarray(q1, dtype=float)
    a0, a1 = np.broadcast_arrays(a0, a1)
    dx = a1[..., 0] - a0[..., 0]
    dy = a1[..., 1] - a0[..., 1]
    d = np.hypot(dx, dy) / r
    th = np.where(d > 0.0, np.arctan2(dy, dx), 0.0)
    a = _mod2pi(a0[..., 2] - th)
    b = _mod2pi(a1[..., 2] - th)
    sa, ca, sb, cb = np.sin(a), np.cos(a), np.sin(b), np.cos(b)
    cab = np.cos(a - b)
    shape = (*d.shape, 6, 3)
    pieces = np.full(shape, np.nan)
    with np.errstate(invalid="ignore", divide="ignore"):
        # LSL
        p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sa - sb)
        tmp = np.arctan2(cb - ca, d + sa - sb)
        ok = p2 >= -_TOL
        pieces[..., 0, 0] = np.where(ok, _mod2pi(-a + tmp), np.nan)
        pieces[..., 0, 1] = np.where(ok, np.sqrt(np.maximum(p2, 0.0)), np.nan)
        pieces[..., 0, 2] = np.where(ok, _mod2pi(b - tmp), np.nan)
        # RSR
        p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sb - sa)
        tmp = np.arctan2(ca - cb, d - sa + sb)
        ok = p2 >= -_TOL
        pieces[..., 1, 0] = np.where(ok, _mod2pi(a - tmp), np.nan)
        pieces[..., 1, 1] = np.where(ok, np.sqrt(np.maximum(p2, 0.0)), np.nan)
        pieces[..., 1, 2] = np.where(ok, _mod2pi(-b + tmp), np.nan)
        # LSR
        p2 = -2.0 + d * d + 2.0 * cab + 2.0 * d * (sa + sb)
        ok = p2 >= -_TOL
        p = np.sqrt(np.maximum(p2, 0.0))
        tmp = np.arctan2(-ca - cb, d + sa + sb) - np.arctan2(-2.0, p)
        pieces[..., 2, 0] = np.where(ok, _mod2pi(-a + tmp), np.nan)
        pieces[..., 2, 1] = np.where(ok, p, np.nan)
        pieces[..., 2, 2] = np.where(ok, _mod2pi(-b + tmp), np.nan)
        # RSL
        p2 = -2.0 + d * d + 2.0 * cab - 2.0 * d * (sa + sb)
        ok = p2 >= -_TOL
        p = np.sqrt(np.maximum(p2, 0.0))
        tmp = np.arctan2(ca + cb, d - sa - sb) - np.arctan2(2.0, p)
        pieces[..., 3, 0] = np.where(ok, _mod2pi(a - tmp), np.nan)
        pieces[..., 3, 1] = np.where(ok, p, np.nan)
        pieces[..., 3, 2] = np.where(ok, _mod2pi(b - tmp), np.nan)
        # RLR
        c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0
        ok = np.abs(c) <= 1.0 + _TOL
        p = _TWO_PI - np.arccos(np.clip(c, -1.0, 1.0))  # in [π, 2π]: not snapped
        t = _mod2pi(a - np.arctan2(ca - cb, d - sa + sb) + 0.5 * p)
        pieces[..., 4, 0] = np.where(ok, t, np.nan)
        pieces[..., 4, 1] = np.where(ok, p, np.nan)
        pieces[..., 4, 2] = np.where(ok, _mod2pi(a - b - t + p), np.nan)
        # LRL
        c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0
        ok = np.abs(c) <= 1.0 + _TOL
        p = _TWO_PI - np.arccos(np.clip(c, -1.0, 1.0))  # in [π, 2π]: not snapped
        t = _mod2pi(-a - np.arctan2(ca - cb, d + sa - sb) + 0.5 * p)
        pieces[..., 5, 0] = np.where(ok, t, np.nan)
        pieces[..., 5, 1] = np.where(ok, p, np.nan)
        pieces[..., 5, 2] = np.where(ok, _mod2pi(b - a - t + p), np.nan)
    length = r * pieces.sum(axis=-1)
    length = np.where(np.isfinite(length), length, np.inf)
    return length, pieces


def word_pieces(word: str, pieces: ArrayLike, r: float) -> list[tuple[float, float]]:
    """The pieces of one Dubins path as ``(curvature, length)`` pairs [1/m, m], zero-length
    pieces dropped (curvature ``+1/r`` for L, ``−1/r`` for R, 0 for S)."""
    out: list[tuple[float, float]] = []
    for ch, val in zip(word, np.asarray(pieces, dtype=float), strict=True):
        length = float(val) * r
        if length <= 1e-12:
            continue
        kappa = 0.0 if ch == "S" else (1.0 / r if ch == "L" else -1.0 / r)
        out.append((kappa, length))
    return out


def path_poses(q0: ArrayLike, pieces: list[tuple[float, float]],
               ds: float) -> NDArray[np.float64]:
    """Poses (n, 3) along a path of ``(curvature, length)`` pieces from ``q0``, at most ``ds``
    apart along the path and including both ends and every junction."""
    x, y, th = (float(v) for v in np.asarray(q0, dtype=float).reshape(3))
    out = [np.array([[x, y, th]])]
    for kappa, length in pieces:
        n = max(1, math.ceil(length / ds))
        s = np.linspace(0.0, length, n + 1)[1:]
        if kappa == 0.0:
            px = x + s * math.cos(th)
            py = y + s * math.sin(th)
            pt = np.full_like(s, th)
        else:
            pt = th + kappa * s
            px = x + (np.sin(pt) - math.sin(th)) / kappa
            py = y - (np.cos(pt) - math.cos(th)) / kappa
        out.append(np.stack([px, py, pt], axis=1))
        x, y, th = float(px[-1]), float(py[-1]), float(pt[-1])
    return np.concatenate(out, axis=0)
