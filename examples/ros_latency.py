"""Pose → cmd_vel latency of the ROS loop: roscore, ``pushmpc ros sim`` and ``pushmpc ros run``.

Run in the ROS venv (``make ros-test`` creates it)::

    .venv-ros/bin/python examples/ros_latency.py [--plant quasistatic|mujoco] [--rate 1]
        [--duration 16] [--json]

A 2 m straight push (0.1 m initial lateral error). Reports two latencies, median and p99:

* *node*: from the arrival of the odometry a control step uses to the publication of its
  ``cmd_vel`` (measured in the controller: waiting for the package pose, the policy step,
  the publication);
* *loop*: from the simulator starting to publish a measurement to the arrival of the next
  ``cmd_vel`` (both directions through the ROS transport, measured in the simulator);

and the periods in which no new command arrived before the simulator's next step, and the true
final error from the plant.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from pushmpc.ros.launch import Roscore

SCENARIO = """
name = "ros-latency"
plant = "{plant}"
duration = {duration}
[task]
speed = 0.15
ramp_time = 3.0
initial_error = [0.0, 0.1, 0.0, 0.0, 0.0]
[[task.segments]]
kind = "line"
length = 2.0
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plant", choices=("quasistatic", "mujoco"), default="quasistatic")
    ap.add_argument("--rate", type=float, default=1.0)
    ap.add_argument("--duration", type=float, default=16.0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp_, Roscore() as core:
        tmp = Path(tmp_)
        scen = tmp / "s.toml"
        scen.write_text(SCENARIO.format(plant=args.plant, duration=args.duration))
        sim = core.start("sim", str(scen), "--out", str(tmp / "sim"), "--rate",
                         str(args.rate), out=tmp / "sim.txt")
        time.sleep(1.0)
        ctl = core.start("run", str(scen), "--out", str(tmp / "ctl"), out=tmp / "ctl.txt")
        limit = 60 + 2 * args.duration / args.rate
        if ctl.wait(limit) != 0 or sim.wait(30) != 0:
            raise SystemExit((tmp / "ctl.txt").read_text() + (tmp / "sim.txt").read_text())
        s = json.loads((tmp / "sim" / "summary.json").read_text())
        c = json.loads((tmp / "ctl" / "summary.json").read_text())
    report = {"plant": args.plant, "rate": args.rate, "steps": s["steps"],
              "node_latency_ms": c["ros"]["latency_ms"],
              "loop_latency_ms": s["pose_to_cmd_latency_ms"],
              "step_time_ms": c["step_time_ms"],
              "periods_without_new_command": s["periods_without_new_command"],
              "true_final_position_error_m": s["final_position_error_m"]}
    if args.json:
        print(json.dumps(report, indent=2))
        return
    n, loop = report["node_latency_ms"], report["loop_latency_ms"]
    print(f"{args.plant}, rate {args.rate:g}, {s['steps']} periods: node latency median "
          f"{n['median']:.2f} ms / p99 {n['p99']:.2f} ms; loop latency median "
          f"{loop['median']:.2f} ms / p99 {loop['p99']:.2f} ms; policy step median "
          f"{report['step_time_ms']['median']:.2f} ms; {s['periods_without_new_command']} "
          f"periods without a new command; true final error "
          f"{s['final_position_error_m']:.4f} m")


if __name__ == "__main__":
    main()
