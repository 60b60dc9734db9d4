"""Validation of the MuJoCo package's floor friction against the exact Coulomb law of the
pressure distribution it claims (full size; ``tests/test_support_model.py`` runs it small).

For every distribution (uniform square and rectangle, corners, an off-centre load, a pressure
grid) and, where it has one, pushmpc 0.1's 4 × 16-tendon model, it measures (the methods are
in ``tests/support_validation.py``, an implementation independent of the plant):

* held twists: friction-wrench direction error [deg] and magnitude ratio against the exact law
  over ``--directions`` twist directions at 0.01, 0.05 and 0.2 m/s;
* constant-wrench slides: from ``--slides`` twists at 0.05 m/s, 0.5 s under 1.1× and 1.5× the
  limit wrench of that twist; the corners' end-position error against the exact law's
  trajectory, as a fraction of their travel;
* breakaway: forces through the centre of pressure in three directions and a couple, as
  multiples of ``μ m g`` and of the exact pure-couple torque (bisection to 0.08 %);
* creep: the largest corner displacement in 3 s under 0.8× those loads (two force directions,
  both couples);
* the controller's ellipsoidal limit surface (``LimitSurface.for_object``) against the exact law
  (direction error over the same twist directions).

Prints a Markdown table (the README's). Run: ``python benchmarks/bench_support_model.py
[--directions 64] [--slides 16] [--only NAME ...]``; about 3–4 minutes on the development machine.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"
os.environ.setdefault("MUJOCO_GL", "egl")

import argparse  # noqa: E402
import contextlib  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from bench_mujoco_plant import legacy_support  # noqa: E402
from pushmpc.model.limit_surface import LimitSurface  # noqa: E402
from pushmpc.model.params import ObjectParams  # noqa: E402
from support_validation import (  # noqa: E402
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

SPEEDS = (0.01, 0.05, 0.2)  # [m/s], |(v, ω c)| with c the half-diagonal
DISTRIBUTIONS: dict[str, ObjectParams] = {
    "uniform": ObjectParams(),
    "uniform 0.45 × 0.25": ObjectParams(size=(0.45, 0.25)),
    "corners": ObjectParams(pressure="corners"),
    "com_offset (0.03, −0.02)": ObjectParams(com_offset=(0.03, -0.02)),
    "pressure_grid 4 × 3": ObjectParams(
        pressure_grid=((1.0, 2.0, 1.5), (0.5, 1.0, 2.0), (1.0, 0.2, 0.8), (1.5, 1.0, 1.0))),
}
LEGACY = ("uniform", "uniform 0.45 × 0.25", "corners")


def ellipsoid_error(law: ExactLaw, obj: ObjectParams, dirs: np.ndarray) -> np.ndarray:
    """Direction error [deg] of the ellipsoidal limit surface's friction wrench."""
    ls = LimitSurface.for_object(obj)
    w = -np.stack([ls.f_max**2 * dirs[:, 0], ls.f_max**2 * dirs[:, 1],
                   ls.m_max**2 * dirs[:, 2]], axis=1)  # ∝ H⁻¹ t, opposing the twist
    return law.compare(w, dirs)[0]


def measure(name: str, obj: ObjectParams, legacy: bool, n_dir: int, n_slide: int,
            law: ExactLaw, slide_law: ExactLaw) -> dict[str, object]:
    ctx = legacy_support() if legacy else contextlib.nullcontext()
    with ctx:
        pkg = Package.of(obj)
    label = "0.1: 4 × 16 tendons" if legacy else f"{_n_support(pkg)} support contacts"
    out: dict[str, object] = {"name": name, "model": label}
    dirs = twist_directions(n_dir, obj)
    for v in SPEEDS:
        res = [held_twist(pkg, s * v) for s in dirs]
        err, mag = law.compare(np.array([r[0] for r in res]), np.array([r[1] for r in res]))
        out[f"dir{v}"] = (float(np.median(err)), float(err.max()))
        out[f"mag{v}"] = (float(mag.min()), float(mag.max()))
    body = pkg.plant.geometry.package_body
    inertia, com = float(pkg.m.body_inertia[body][2]), pkg.m.body_ipos[body][:2].copy()
    for k in (1.1, 1.5):
        errs = []
        for s in twist_directions(n_slide, obj):
            tw0 = s * 0.05
            wrench = -k * slide_law.wrench(tw0)
            exact = corners_of(exact_slide(slide_law, obj, inertia, com, tw0, wrench, 0.5), obj)
            sim = corners_of(mujoco_slide(pkg, tw0, wrench, 0.5), obj)
            travel = np.hypot(*(exact - corners_of(np.zeros(3), obj)).T).max()
            errs.append(np.hypot(*(sim - exact).T).max() / travel)
        out[f"slide{k}"] = (float(np.median(errs)), float(np.max(errs)))
    cop = law.cop
    forces = [force_through(cop, a, law.f_max) for a in (0.0, math.pi / 7, math.pi / 4)]
    couple = np.array([0.0, 0.0, law.m_max])
    out["breakaway_force"] = [breakaway(pkg, f) for f in forces]
    out["breakaway_couple"] = breakaway(pkg, couple)
    loads = [forces[0], force_through(cop, 2.0, law.f_max), couple, -couple]
    out["creep"] = max(moves(pkg, 0.8 * f, T=3.0)[1] for f in loads)
    return out


def _n_support(pkg: Package) -> int:
    m = pkg.m
    return sum(1 for i in range(m.npair)
               if mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_PAIR, i).startswith("floor_support"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--directions", type=int, default=64, help="held-twist directions (64)")
    ap.add_argument("--slides", type=int, default=16, help="slide directions (16)")
    ap.add_argument("--only", nargs="*", default=None, help="distribution names to run")
    ap.add_argument("--no-legacy", action="store_true", help="skip pushmpc 0.1's model")
    args = ap.parse_args()
    print(f"machine: {platform.machine()} {platform.processor() or '?'}, {os.cpu_count()} CPUs, "
          f"Python {platform.python_version()}, MuJoCo {mujoco.__version__}; exact law: 300 × "
          f"300 midpoint quadrature (150 × 150 in the slides), {args.directions} twist "
          f"directions, {args.slides} slides per factor")
    rows = []
    t0 = time.perf_counter()
    for name, obj in DISTRIBUTIONS.items():
        if args.only and name not in args.only:
            continue
        law, slide_law = ExactLaw.of(obj, 300), ExactLaw.of(obj, 150)
        ell = ellipsoid_error(law, obj, twist_directions(400, obj))
        for legacy in ((False, True) if name in LEGACY and not args.no_legacy else (False,)):
            r = measure(name, obj, legacy, args.directions, args.slides, law, slide_law)
            r["ellipsoid"] = (float(np.median(ell)), float(ell.max()))
            rows.append(r)
            print(f"  {name} / {r['model']}: done at {time.perf_counter() - t0:.0f} s",
                  file=sys.stderr, flush=True)
    head = ("| distribution | model | direction error median / max [°] at 0.01, 0.05, 0.2 m/s "
            "| magnitude min–max | slides 1.1× / 1.5× median / max [% of corner travel] "
            "| breakaway force; couple [% off exact, ±0.04] | creep 0.8×, 3 s [mm] "
            "| ellipsoid median / max [°] |")
    print(head)
    print("|" + "---|" * 8)
    for r in rows:
        dirs = ", ".join(f"{r[f'dir{v}'][0]:.2f} / {r[f'dir{v}'][1]:.2f}" for v in SPEEDS)
        lo = min(r[f"mag{v}"][0] for v in SPEEDS)
        hi = max(r[f"mag{v}"][1] for v in SPEEDS)
        sl = ", ".join(f"{100 * r[f'slide{k}'][0]:.2f} / {100 * r[f'slide{k}'][1]:.2f}"
                       for k in (1.1, 1.5))
        bf = [100 * (b - 1) for b in r["breakaway_force"]]
        bc = 100 * (r["breakaway_couple"] - 1)
        br = f"{min(bf):+.2f} … {max(bf):+.2f}; {bc:+.2f}"
        print(f"| {r['name']} | {r['model']} | {dirs} | {lo:.3f}–{hi:.3f} | {sl} | {br} "
              f"| {1e3 * r['creep']:.3f} | {r['ellipsoid'][0]:.1f} / {r['ellipsoid'][1]:.1f} |")


if __name__ == "__main__":
    main()
