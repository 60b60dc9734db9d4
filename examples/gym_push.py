"""The LTV-MPC and a random policy on the Gymnasium environment ``pushmpc/Push-v0``.

The MPC is the paper's controller designed for the nominal scenario (and, as a third policy,
with our ``object_feedback`` extension, which steers the measured package instead of the
robot); each episode draws the package's friction, mass and offsets from the environment's
``np_random`` (seeded by episode).
The MPC acts through the environment's input, ``action = u[k] / (a_max, ε_max)``::

    python examples/gym_push.py --episodes 20 [--plant mujoco] [--json]

Reports, per policy: mean return, success rate (package within 1 cm of its reference at the
end, still on the bumper), episodes that lost the package, mean final position error.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from typing import Any

import gymnasium as gym
import numpy as np

import pushmpc
import pushmpc.envs

POLICIES = ("mpc", "mpc-object-feedback", "random")


def run_episode(env: pushmpc.envs.PushEnv, seed: int, policy: str) -> dict[str, Any]:
    """One episode with ``policy`` in :data:`POLICIES`; returns its outcome."""
    env.reset(seed=seed)
    ctrl = None
    if policy.startswith("mpc"):
        sc = env.scenario  # the nominal model, not the drawn one
        # "mpc" is the paper's method (object feedback off, whatever the default); the
        # extension steers the measured package
        sc = sc.with_(controller=replace(sc.controller,
                                         object_feedback=policy == "mpc-object-feedback"))
        ctrl = pushmpc.make_controller(sc)
        ctrl.reset(*env.command)
    total, steps, t0 = 0.0, 0, time.perf_counter()
    while True:
        if ctrl is not None:
            step = ctrl.step(env.measurement)
            action = env.action_from_input(step.inputs)
        else:
            action = env.action_space.sample()
        _, reward, terminated, truncated, info = env.step(action)
        total += float(reward)
        steps += 1
        if terminated or truncated:
            break
    return {"return": total, "steps": steps, "success": bool(info["is_success"]),
            "lost": bool(terminated), "final_error_m": float(info["position_error"]),
            "wall_s": time.perf_counter() - t0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--plant", choices=("quasistatic", "mujoco"), default="quasistatic")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    env = gym.make("pushmpc/Push-v0", plant=args.plant).unwrapped
    assert isinstance(env, pushmpc.envs.PushEnv)
    report = {}
    for policy in POLICIES:
        eps = [run_episode(env, seed, policy) for seed in range(args.episodes)]
        report[policy] = {
            "episodes": len(eps),
            "mean_return": float(np.mean([e["return"] for e in eps])),
            "success_rate": float(np.mean([e["success"] for e in eps])),
            "lost": int(sum(e["lost"] for e in eps)),
            "mean_steps": float(np.mean([e["steps"] for e in eps])),
            "mean_final_error_m": float(np.mean([e["final_error_m"] for e in eps])),
            "max_final_error_m": float(np.max([e["final_error_m"] for e in eps])),
        }
    env.close()
    if args.json:
        print(json.dumps(report, indent=2))
        return
    print(f"pushmpc/Push-v0 ({args.plant}, {args.episodes} episodes, max {env.max_steps} steps)")
    print(f"{'policy':<20} {'return':>8} {'success':>8} {'lost':>5} {'steps':>6} "
          f"{'final err mean/max [m]':>24}")
    for name, r in report.items():
        print(f"{name:<20} {r['mean_return']:>8.1f} {r['success_rate']:>8.0%} {r['lost']:>5d} "
              f"{r['mean_steps']:>6.0f} {r['mean_final_error_m']:>11.4f} / "
              f"{r['max_final_error_m']:.4f}")


if __name__ == "__main__":
    main()
