"""Seeded Monte Carlo of the closed loop under model error, sensing, shoves and solver faults.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_robustness.py [--qs 200] [--mujoco 40]
[--seed 0] [--workers 2] [--methods paper,default] [--out benchmarks/results]``.

Every case is a scenario (built through :func:`pushmpc.scenario_from_dict`, as a TOML file
would be) drawn from one seeded generator, case ``i`` from ``SeedSequence([seed, i])``:

* path: a straight line (3–5 m) or a curve (1.5 m line, an arc of radius 2–3 m through ±45–90°,
  1 m line), equally likely; initial lateral offset φ = e_y(0) ~ U[−0.3, 0.3] m; 0.15 m/s;
* the plant's package (``[true_object]``) against the controller's ``[object]`` (0.3 × 0.3 m,
  2 kg, μ_ground 0.5, μ_pusher 0.3): μ_pusher × U[0.6, 1.5], mass × U[0.5, 2],
  μ_ground × U[0.5, 1.5];
* ``[sensing]``: position noise σ ~ U[0, 5] mm, heading noise σ ~ U[0, 0.5]°, delay 0, 1 or 2
  periods, dropout ~ U[0, 10] %;
* one 3 cm shove of the package (``[[disturbances]]``) at a time ~ U[ramp end, path end − 5 s],
  in a direction ~ U[−90°, 90°] from the path's heading at that time (along the bumper either
  way, or forward; never into the bumper);
* ``[faults]``: 10 % of the QP solves reported failed; the scenario's ``seed`` = the case index.

Each case runs once per method on the same draws (``paper``: the paper's method, object feedback
off and friction margin 1; ``default``: the controller's defaults; ``margin`` and
``default-margin``: those two planning with μ_pusher × 0.6). Success: the package ends
≤ 2 cm from its reference and contact was lost for ≤ 1 s in total. A crash (any exception) is
counted and reported. Writes ``robustness.json`` (every case and outcome), ``robustness.md``
(the table) and ``robustness.png`` (success rate against each factor) into ``--out``.

The same Monte Carlo through ``pushmpc sweep`` (``examples/sweep_robustness_{line,curve}.toml``,
run with and without ``--plant mujoco``): ``python benchmarks/bench_robustness.py --from-sweeps
DIR [DIR ...]`` reads the ledgers back and draws the same table and figure
(``robustness_sweeps.{md,png}``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
import traceback
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np

from pushmpc.control.settings import PAPER_METHOD
from pushmpc.experiments.bench import machine_info
from pushmpc.reference import PathReference
from pushmpc.scenario import Segment, scenario_from_dict
from pushmpc.simulation import simulate

SPEED, RAMP, SETTLE = 0.15, 3.0, 10.0
NOMINAL = {"size": [0.3, 0.3], "height": 0.2, "mass": 2.0, "mu_ground": 0.5, "mu_pusher": 0.3}
#: Controller settings per method (``default``: none given, the defaults).
METHODS: dict[str, dict[str, Any]] = {
    "paper": dict(PAPER_METHOD),
    "default": {},
    "margin": {"object_feedback": False, "friction_margin": 0.6},
    "default-margin": {"friction_margin": 0.6},
}
SUCCESS_ERROR_M, SUCCESS_LOST_S = 0.02, 1.0
FACTORS = (  # (key in the case, label, bins)
    ("mu_pusher_factor", "μ_pusher factor", (0.6, 0.8, 1.0, 1.25, 1.5)),
    ("mass_factor", "mass factor", (0.5, 0.875, 1.25, 1.625, 2.0)),
    ("mu_ground_factor", "μ_ground factor", (0.5, 0.75, 1.0, 1.25, 1.5)),
    ("position_noise_mm", "position noise σ [mm]", (0.0, 1.25, 2.5, 3.75, 5.0)),
    ("heading_noise_deg", "heading noise σ [°]", (0.0, 0.125, 0.25, 0.375, 0.5)),
    ("delay_steps", "delay [periods]", (-0.5, 0.5, 1.5, 2.5)),
    ("dropout", "dropout", (0.0, 0.025, 0.05, 0.075, 0.1)),
    ("phi", "initial offset φ [m]", (-0.3, -0.15, 0.0, 0.15, 0.3)),
    ("shove_angle_deg", "shove direction from heading [°]", (-90, -45, 0, 45, 90)),
)


def draw_case(seed: int, i: int) -> dict[str, Any]:
    """Case ``i`` of the Monte Carlo (plain numbers, JSON-ready)."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, i]))
    curve = bool(rng.random() < 0.5)
    if curve:
        sign = 1.0 if rng.random() < 0.5 else -1.0
        segments = [{"kind": "line", "length": 1.5},
                    {"kind": "arc", "radius": float(rng.uniform(2.0, 3.0)),
                     "angle_deg": float(sign * rng.uniform(45.0, 90.0))},
                    {"kind": "line", "length": 1.0}]
    else:
        segments = [{"kind": "line", "length": float(rng.uniform(3.0, 5.0))}]
    case = {
        "index": i, "path": "curve" if curve else "line", "segments": segments,
        "phi": float(rng.uniform(-0.3, 0.3)),
        "mu_pusher_factor": float(rng.uniform(0.6, 1.5)),
        "mass_factor": float(rng.uniform(0.5, 2.0)),
        "mu_ground_factor": float(rng.uniform(0.5, 1.5)),
        "position_noise_mm": float(rng.uniform(0.0, 5.0)),
        "heading_noise_deg": float(rng.uniform(0.0, 0.5)),
        "delay_steps": int(rng.integers(0, 3)),
        "dropout": float(rng.uniform(0.0, 0.1)),
        "shove_fraction": float(rng.random()),
        "shove_angle_deg": float(rng.uniform(-90.0, 90.0)),
    }
    ref = PathReference(tuple(Segment(**s) for s in segments), SPEED, RAMP, (0.0, 0.0, 0.0),
                        0.25 + 0.15)
    t_shove = RAMP + case["shove_fraction"] * (ref.duration - 5.0 - RAMP)
    heading = float(ref.object(np.array([t_shove]))[0, 2])
    ang = heading + math.radians(case["shove_angle_deg"])
    case["shove_time"] = t_shove
    case["object_shift"] = [0.03 * math.cos(ang), 0.03 * math.sin(ang), 0.0]
    case["duration"] = math.ceil(ref.duration + SETTLE)
    return case


def case_scenario(case: dict[str, Any], plant: str, method: str) -> dict[str, Any]:
    """The scenario (as a parsed TOML document) of one case."""
    return {
        "name": f"mc-{case['index']}-{method}", "plant": plant, "duration": case["duration"],
        "seed": case["index"],
        "object": dict(NOMINAL),
        "true_object": {"mu_pusher": NOMINAL["mu_pusher"] * case["mu_pusher_factor"],
                        "mass": NOMINAL["mass"] * case["mass_factor"],
                        "mu_ground": NOMINAL["mu_ground"] * case["mu_ground_factor"]},
        "task": {"speed": SPEED, "ramp_time": RAMP,
                 "initial_error": [0.0, case["phi"], 0.0, 0.0, 0.0],
                 "segments": case["segments"]},
        "controller": dict(METHODS[method]),
        "sensing": {"position_noise": case["position_noise_mm"] * 1e-3,
                    "heading_noise_deg": case["heading_noise_deg"],
                    "delay_steps": case["delay_steps"], "dropout": case["dropout"]},
        "disturbances": [{"time": case["shove_time"], "object_shift": case["object_shift"]}],
        "faults": {"qp_failure_rate": 0.1},
    }


def run_case(job: tuple[dict[str, Any], str, str]) -> dict[str, Any]:
    """One case with one method on one plant; never raises (a crash is an outcome)."""
    case, plant, method = job
    t0 = time.perf_counter()
    out: dict[str, Any] = {"index": case["index"], "plant": plant, "method": method}
    try:
        res = simulate(scenario_from_dict(case_scenario(case, plant, method)))
        s = res.summary
        out.update(crashed=False, final_error_m=s["final_position_error_m"],
                   contact_lost_s=s["contact_lost_s"], max_slip_m=s["max_lateral_slip_m"],
                   qp_failures=s["qp_failures"],
                   success=bool(s["final_position_error_m"] <= SUCCESS_ERROR_M
                                and s["contact_lost_s"] <= SUCCESS_LOST_S))
    except Exception as exc:  # a crash is what we count
        out.update(crashed=True, success=False, error=f"{type(exc).__name__}: {exc}",
                   traceback=traceback.format_exc(limit=4))
    out["wall_s"] = time.perf_counter() - t0
    return out


def _rate(rows: list[dict[str, Any]]) -> float:
    return sum(r["success"] for r in rows) / len(rows) if rows else math.nan


def _table(cases: dict[int, dict[str, Any]], results: list[dict[str, Any]],
           methods: list[str]) -> str:
    lines = ["| plant | method | runs | success | final error median / p95 / max [mm] | "
             "contact lost > 1 s | crashes | line | curve |",
             "|---|---|---|---|---|---|---|---|---|"]
    for plant in ("quasistatic", "mujoco"):
        for m in methods:
            rows = [r for r in results if r["plant"] == plant and r["method"] == m]
            if not rows:
                continue
            ok = [r for r in rows if not r["crashed"]]
            err = np.array([r["final_error_m"] for r in ok]) * 1e3
            lost = sum(r["contact_lost_s"] > SUCCESS_LOST_S for r in ok)
            by = {k: [r for r in rows if cases[r["index"]]["path"] == k] for k in ("line", "curve")}
            lines.append(
                f"| {plant} | {m} | {len(rows)} | **{100 * _rate(rows):.1f} %** "
                f"({sum(r['success'] for r in rows)}) | "
                f"{np.median(err):.1f} / {np.percentile(err, 95):.1f} / {err.max():.1f} | "
                f"{lost} | {len(rows) - len(ok)} | {100 * _rate(by['line']):.0f} % | "
                f"{100 * _rate(by['curve']):.0f} % |")
    return "\n".join(lines)


def _figure(cases: dict[int, dict[str, Any]], results: list[dict[str, Any]],
            methods: list[str], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 3, figsize=(13, 10), sharey=True)
    styles = {"quasistatic": "-", "mujoco": "--"}
    colours = {"paper": "tab:blue", "default": "tab:red", "margin": "tab:gray",
               "default-margin": "tab:orange"}
    order = sorted(methods, key=lambda m: m == "default")  # the default drawn on top
    for ax, (key, label, edges) in zip(axes.ravel(), FACTORS, strict=True):
        centres = 0.5 * (np.asarray(edges[:-1]) + np.asarray(edges[1:]))
        for plant in ("quasistatic", "mujoco"):
            for m in order:
                rows = [r for r in results if r["plant"] == plant and r["method"] == m]
                if not rows:
                    continue
                x = np.array([cases[r["index"]][key] for r in rows], dtype=float)
                ok = np.array([r["success"] for r in rows], dtype=float)
                b = np.clip(np.digitize(x, edges[1:-1]), 0, len(centres) - 1)
                rate = [ok[b == j].mean() * 100 if (b == j).any() else np.nan
                        for j in range(len(centres))]
                main = m in ("paper", "default")
                ax.plot(centres, rate, styles[plant], marker="o" if main else ".",
                        color=colours.get(m), lw=2.0 if main else 1.0, alpha=1.0 if main else 0.6,
                        label=f"{m} ({plant}, n={len(rows)})")
        ax.set_xlabel(label)
        ax.set_ylim(-2, 102)
        ax.grid(alpha=0.3)
    for ax in axes[:, 0]:
        ax.set_ylabel("success rate [%]")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=8)
    fig.suptitle("Success (final error ≤ 2 cm, contact lost ≤ 1 s) against each factor: "
                 "share of the runs in each bin (solid: quasi-static, dashed: MuJoCo)")
    fig.tight_layout(rect=(0.0, 0.06, 1.0, 1.0))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def cases_from_sweeps(folders: list[Path]) -> tuple[dict[str, dict[str, Any]],
                                                     list[dict[str, Any]], list[str]]:
    """Cases and outcomes read back from ``pushmpc sweep`` ledgers (``DIR/results.sqlite``).

    Each row's fully resolved scenario (the ledger's ``scenario`` column) gives the factors in
    this benchmark's terms: the plant's package against the controller's (factors), sensing,
    φ, the shove's direction from the path's heading at its time; the method is ``default`` or
    ``paper`` from ``controller.object_feedback``. A row whose status is not ``completed``
    counts as a crash. Success is this benchmark's criterion (the sweep files use the same).
    """
    import sqlite3

    cases: dict[str, dict[str, Any]] = {}
    results: list[dict[str, Any]] = []
    methods: list[str] = []
    for folder in folders:
        path = folder / "results.sqlite"
        if not path.is_file():
            raise SystemExit(f"--from-sweeps: no ledger at {path}")
        con = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True)
        con.row_factory = sqlite3.Row
        rows = [dict(r) for r in con.execute("SELECT * FROM runs ORDER BY key")]
        con.close()
        for row in rows:
            sc = json.loads(row["scenario"])
            segs = sc["task"]["segments"]
            path_kind = "line" if len(segs) == 1 and segs[0]["kind"] == "line" else "curve"
            obj, true, sens = sc["object"], sc.get("true_object", {}), sc.get("sensing", {})
            ref = PathReference(tuple(Segment(**g) for g in segs), sc["task"]["speed"],
                                sc["task"]["ramp_time"], (0.0, 0.0, 0.0), 0.25 + 0.15)
            dist = sc["disturbances"][0]
            heading = float(ref.object(np.array([dist["time"]]))[0, 2])
            dx, dy = dist["object_shift"][:2]
            rel = math.degrees(math.atan2(math.sin(math.atan2(dy, dx) - heading),
                                          math.cos(math.atan2(dy, dx) - heading)))
            index = f"{sc['name']}-{sc['seed']}"
            cases.setdefault(index, {
                "index": index, "path": path_kind, "phi": sc["task"]["initial_error"][1],
                "mu_pusher_factor": true.get("mu_pusher", obj["mu_pusher"]) / obj["mu_pusher"],
                "mass_factor": true.get("mass", obj["mass"]) / obj["mass"],
                "mu_ground_factor": true.get("mu_ground", obj["mu_ground"]) / obj["mu_ground"],
                "position_noise_mm": 1e3 * sens.get("position_noise", 0.0),
                "heading_noise_deg": sens.get("heading_noise_deg", 0.0),
                "delay_steps": sens.get("delay_steps", 0), "dropout": sens.get("dropout", 0.0),
                "shove_angle_deg": rel})
            method = ("paper" if sc.get("controller", {}).get("object_feedback") is False
                      else "default")
            if method not in methods:
                methods.append(method)
            crashed = row["status"] != "completed"
            out: dict[str, Any] = {"index": index, "plant": sc["plant"], "method": method,
                                   "crashed": crashed, "wall_s": row["wall_time_s"]}
            if crashed:
                out.update(success=False, error=row["error"])
            else:
                out.update(final_error_m=row["final_position_error_m"],
                           contact_lost_s=row["contact_lost_s"],
                           success=bool(row["final_position_error_m"] <= SUCCESS_ERROR_M
                                        and row["contact_lost_s"] <= SUCCESS_LOST_S))
            results.append(out)
    return cases, results, sorted(methods, key=lambda m: m != "paper")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--qs", type=int, default=200, help="quasi-static cases")
    ap.add_argument("--mujoco", type=int, default=40, help="MuJoCo cases (the first N)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--methods", default="paper,default")
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    ap.add_argument("--replot", action="store_true",
                    help="redraw table and figure from --out/robustness.json, run nothing")
    ap.add_argument("--from-sweeps", type=Path, nargs="+", metavar="DIR",
                    help="draw table and figure (robustness_sweeps.{md,png}) from these "
                         "`pushmpc sweep` output folders, run nothing")
    args = ap.parse_args(argv)
    if args.from_sweeps:
        cases_s, results_s, meths = cases_from_sweeps(args.from_sweeps)
        table = _table(cases_s, results_s, meths)
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "robustness_sweeps.md").write_text(
            "From the ledgers of " + ", ".join(f"`{d}`" for d in args.from_sweeps)
            + f" ({len(results_s)} runs).\n\n{table}\n", encoding="utf-8")
        _figure(cases_s, results_s, meths, args.out / "robustness_sweeps.png")
        print(table)
        return 0
    if args.replot:
        data = json.loads((args.out / "robustness.json").read_text(encoding="utf-8"))
        cases_r = {c["index"]: c for c in data["cases"]}
        meths = list(data["methods"])
        print(_table(cases_r, data["results"], meths))
        _figure(cases_r, data["results"], meths, args.out / "robustness.png")
        return 0
    methods = args.methods.split(",")
    for m in methods:
        if m not in METHODS:
            ap.error(f"--methods: unknown {m!r}; choose from {', '.join(METHODS)}")
    n = max(args.qs, args.mujoco)
    cases = {i: draw_case(args.seed, i) for i in range(n)}
    jobs = [(cases[i], "quasistatic", m) for i in range(args.qs) for m in methods]
    jobs += [(cases[i], "mujoco", m) for i in range(args.mujoco) for m in methods]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        results = list(pool.map(run_case, jobs, chunksize=2))
    wall = time.perf_counter() - t0
    args.out.mkdir(parents=True, exist_ok=True)
    table = _table(cases, results, methods)
    crashes = [r for r in results if r["crashed"]]
    (args.out / "robustness.md").write_text(
        f"Seed {args.seed}; {args.qs} quasi-static and {args.mujoco} MuJoCo cases per method; "
        f"{wall:.0f} s wall on {args.workers} workers.\n\n{table}\n", encoding="utf-8")
    (args.out / "robustness.json").write_text(json.dumps(
        {"seed": args.seed, "methods": {m: METHODS[m] for m in methods}, "wall_s": wall,
         "machine": machine_info(), "cases": list(cases.values()), "results": results},
        indent=1), encoding="utf-8")
    _figure(cases, results, methods, args.out / "robustness.png")
    print(table)
    for r in crashes:
        print(f"CRASH case {r['index']} {r['plant']} {r['method']}: {r['error']}")
    print(f"{len(results)} runs in {wall:.0f} s -> {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
