"""Closed-loop effect of telling the controller the package's own support law (issue 20).

The same package (contents off-centre: ``com_offset``) and the same path, on the MuJoCo plant,
with two controllers:

* **own law**: ``[object] com_offset`` set; the controller takes ``LimitSurface.for_object`` of
  ``[object]`` (the breakaway torque of the off-centre pressure);
* **nominal law**: ``[object]`` without it and the offset in ``[true_object]`` only; the plant's
  package is the same, the controller assumes the nominal uniform law (what it was told before
  issue 20 whatever ``[object]`` said).

Prints a Markdown table: the object's cross-track (lateral) error against its reference, mean
and max of its absolute value, and the final position and orientation errors.
Run: ``python benchmarks/bench_support_law.py [--plant mujoco] [--duration 10]
[--offsets 0.0,0.045 ...]``: a 1.5 m line pushed 4 cm off-centre, ``--duration`` s a run.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import time  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from pushmpc.model.limit_surface import LimitSurface  # noqa: E402
from pushmpc.scenario import scenario_from_dict  # noqa: E402
from pushmpc.simulation import make_controller, simulate  # noqa: E402


def scenario(offset: tuple[float, float], law: str, plant: str, duration: float) -> dict:
    """The package with ``com_offset = offset``, known to the controller (``law = "own"``) or
    only to the plant (``"nominal"``)."""
    data: dict[str, Any] = {
        "name": f"support-law-{law}", "plant": plant, "duration": duration,
        "object": {"size": [0.3, 0.3], "mass": 2.0, "mu_ground": 0.5, "mu_pusher": 0.15},
        "task": {"speed": 0.15, "ramp_time": 2.0, "object_offset": 0.04,
                 "initial_error": [0.0, 0.0, 0.0, 0.0, 0.0],
                 "segments": [{"kind": "line", "length": 1.5}]},
    }
    if law == "own":
        data["object"]["com_offset"] = list(offset)
    else:
        data["true_object"] = {"com_offset": list(offset)}
    return data


def metrics(log: dict[str, np.ndarray]) -> dict[str, float]:
    """Cross-track error of the object against its reference (left of the reference's heading
    positive), and the final errors."""
    dx, dy = log["obj_x"] - log["ref_obj_x"], log["obj_y"] - log["ref_obj_y"]
    th = log["ref_obj_theta"]
    lat = -np.sin(th) * dx + np.cos(th) * dy
    ok = np.isfinite(lat)
    dth = np.angle(np.exp(1j * (log["obj_theta"] - th)))
    return {"lat_mean": float(np.abs(lat[ok]).mean()), "lat_max": float(np.abs(lat[ok]).max()),
            "final_pos": float(np.hypot(dx[-1], dy[-1])),
            "final_theta_deg": float(np.degrees(abs(dth[-1])))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--plant", default="mujoco", choices=("mujoco", "quasistatic"))
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--offsets", nargs="+", default=["0.0,0.045", "0.025,-0.02"],
                    help="com_offset dx,dy [m] (uniform: 6|dx|/L + 6|dy|/W <= 1)")
    args = ap.parse_args()
    print(f"plant = {args.plant}, duration = {args.duration:g} s, 0.3 x 0.3 m box, 2 kg\n")
    print("| com_offset [m] | controller's law | m_max [N·m] | mean / max lateral error [mm] "
          "| final position error [mm] | final heading error [deg] | wall [s] |")
    print("|---|---|---|---|---|---|---|")
    for text in args.offsets:
        off = tuple(float(v) for v in text.split(","))
        for law in ("nominal", "own"):
            sc = scenario_from_dict(scenario(off, law, args.plant, args.duration))
            ls = make_controller(sc).limit_surface
            assert (ls == LimitSurface.for_object(sc.plant_object)) == (law == "own")
            t0 = time.perf_counter()
            res = simulate(sc)
            wall = time.perf_counter() - t0
            m = metrics(res.log)
            fail = f" ({res.failure})" if res.failure else ""
            print(f"| ({off[0]:g}, {off[1]:g}) | {law}{fail} | {ls.m_max:.4f} | "
                  f"{1e3 * m['lat_mean']:.1f} / {1e3 * m['lat_max']:.1f} | "
                  f"{1e3 * m['final_pos']:.1f} | {m['final_theta_deg']:.2f} | {wall:.0f} |",
                  flush=True)


if __name__ == "__main__":
    main()
