"""A sweep's results from its ledger: ``results.csv``, ``summary.md`` and figures.

**Success** is scenario-independent: a run succeeds when its status is ``completed`` and each
metric of the sweep's ``[success]`` table is at most its bound (default:
``final_position_error_m ≤ 0.01``); a missing metric counts as not met. Success rates carry
Wilson score 95 % intervals (:func:`wilson`). Only runs of the current sweep file are reported;
rows of runs that an edited sweep file no longer contains stay in the ledger.
"""

from __future__ import annotations

import csv
import json
import math
import re
from pathlib import Path
from typing import Any

from pushmpc.sweep.ledger import Ledger
from pushmpc.sweep.spec import RunSpec, Sweep

__all__ = ["Z95", "groups", "is_success", "report_rows", "wilson", "write_reports"]

#: Two-sided 95 % standard normal quantile.
Z95 = 1.959963984540054
_BINS = 5


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion ``k/n``:
    ``(p̂ + z²/2n ± z √(p̂(1−p̂)/n + z²/4n²)) / (1 + z²/n)``; (0, 1) for n = 0."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, centre - half), min(1.0, centre + half)


def is_success(row: dict[str, Any], criterion: dict[str, float]) -> bool:
    """Completed and every ``criterion`` metric ≤ its bound."""
    if row.get("status") != "completed":
        return False
    for metric, bound in criterion.items():
        v = row.get(metric)
        if not isinstance(v, int | float) or isinstance(v, bool) or not v <= bound:
            return False
    return True


def report_rows(sweep: Sweep, runs: list[RunSpec], ledger: Ledger) -> list[dict[str, Any]]:
    """The ledger's rows of the sweep's runs, in enumeration order, with ``success`` (0/1)
    and the swept values as the run specs hold them (lists as lists)."""
    by_key = {r["key"]: r for r in ledger.rows()}
    out = []
    for run in runs:
        row = by_key.get(run.key)
        if row is None:
            continue
        row = {**row, **run.params}
        row["success"] = int(is_success(row, sweep.success))
        out.append(row)
    return out


def label(value: Any) -> str:
    """A swept value as text: floats by ``repr``, lists bracketed, booleans lower case."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(label(v) for v in value) + "]"
    return str(value)


def _is_real(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def groups(sweep: Sweep, rows: list[dict[str, Any]],
           param: str) -> list[tuple[str, float | None, list[dict[str, Any]]]]:
    """Rows grouped by one swept field: ``(label, x, rows)`` per grid value or ``choice``
    (numbers by value, other values in the file's order), or per quantile bin of a
    continuous ``[random]`` field (x = bin centre; one group per value when there are at most
    five distinct values; a vector by its first element). ``x`` is None for a non-numeric
    value."""
    spec = sweep.random.get(param)
    if param in sweep.grid or (spec is not None and spec.kind == "choice"):
        values = sweep.grid[param] if param in sweep.grid else list(spec.args)  # type: ignore
        seen: dict[str, list[dict[str, Any]]] = {}
        order: list[tuple[str, Any]] = []
        for row in rows:
            lab = label(row[param])
            if lab not in seen:
                seen[lab] = []
                order.append((lab, row[param]))
            seen[lab].append(row)
        if all(_is_real(v) for _, v in order):  # numbers: by value, so the axis reads left
            order.sort(key=lambda t: float(t[1]))  # to right whatever the file's order
        else:  # labels (booleans, strings, vectors): the file's order, unknown values last
            rank = {label(v): i for i, v in enumerate(values)}
            order.sort(key=lambda t: rank.get(t[0], len(rank)))
        return [(lab, float(v) if _is_real(v) else None, seen[lab]) for lab, v in order]
    by_value: dict[float, list[dict[str, Any]]] = {}
    first = False  # a vector (``scale`` of a vector field): binned by its first element
    for r in rows:
        v = r[param]
        if isinstance(v, list | tuple) and v and _is_real(v[0]):
            v, first = v[0], True
        if _is_real(v):
            by_value.setdefault(float(v), []).append(r)
    distinct = sorted(by_value)
    n_bins = min(_BINS, len(distinct))
    out: list[tuple[str, float | None, list[dict[str, Any]]]] = []
    for b in range(n_bins):
        chunk = distinct[b * len(distinct) // n_bins:(b + 1) * len(distinct) // n_bins]
        part = [r for v in chunk for r in by_value[v]]
        lo, hi = chunk[0], chunk[-1]
        lab = f"{lo:.4g}" if lo == hi else f"{lo:.4g} – {hi:.4g}"
        out.append((lab + (" (first element)" if first else ""), 0.5 * (lo + hi), part))
    return out


def _columns(ledger: Ledger, sweep: Sweep) -> list[str]:
    metrics = [c for c in ledger.metric_columns() if c != "wall_time_s"]
    return ["key", "seed", *sweep.parameters, "status", "success", *metrics, "wall_time_s",
            "error"]


def _csv_cell(value: Any) -> Any:
    if isinstance(value, list | tuple):
        return json.dumps(value)
    if isinstance(value, float):
        return repr(value)
    return "" if value is None else value


def write_csv(rows: list[dict[str, Any]], columns: list[str], path: Path) -> None:
    """``results.csv``: one line per run, floats by ``repr`` (exact), lists as JSON."""
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(columns)
        for row in rows:
            w.writerow([_csv_cell(row.get(c)) for c in columns])


def _fmt(x: Any) -> str:
    return "—" if not _is_real(x) or not math.isfinite(x) else f"{x:.4g}"


def _median(values: list[float]) -> float:
    if not values:
        return math.nan
    s = sorted(values)
    m = len(s) // 2
    return s[m] if len(s) % 2 else 0.5 * (s[m - 1] + s[m])


def _rate_line(rows: list[dict[str, Any]]) -> tuple[int, int, str]:
    k, n = sum(r["success"] for r in rows), len(rows)
    lo, hi = wilson(k, n)
    rate = f"{100 * k / n:.1f} %" if n else "—"
    return k, n, f"{rate} [{100 * lo:.1f}, {100 * hi:.1f}]"


def summary_markdown(sweep: Sweep, rows: list[dict[str, Any]], n_runs: int, out: Path,
                     figures: list[str]) -> str:
    """The text of ``summary.md``."""
    primary = next(iter(sweep.success))
    crit = " and ".join(f"`{m}` ≤ {b:g}" for m, b in sweep.success.items())
    status = {s: sum(1 for r in rows if r["status"] == s)
              for s in ("completed", "error", "failed")}
    k, n, rate = _rate_line(rows)
    lines = [f"# Sweep `{sweep.name}`", "",
             f"Scenario `{sweep.scenario_path}`, {len(sweep.seeds)} seed(s) per grid point, "
             f"{n_runs} runs: {len(rows)} in the ledger ({status['completed']} completed, "
             f"{status['error']} error, {status['failed']} failed)"
             + ("" if len(rows) == n_runs else f", {n_runs - len(rows)} not run yet") + ".", "",
             f"**Success** = status `completed` and {crit}. "
             f"Overall: **{k}/{n} = {rate}** (Wilson 95 % interval, in %).", ""]
    missing = [m for m in sweep.success if not any(m in r for r in rows)]
    if missing:
        lines += [f"Note: no run reports {', '.join(missing)}; no run can succeed.", ""]
    for param in sweep.parameters:
        kind = "grid" if param in sweep.grid else f"random, {sweep.random[param].kind}"
        lines += [f"## `{param}` ({kind})", "",
                  f"| value | runs | successes | success rate [95 % CI] | median {primary} | "
                  f"max {primary} |", "|---|---|---|---|---|---|"]
        for lab, _, part in groups(sweep, rows, param):
            pk, pn, prate = _rate_line(part)
            vals = [r[primary] for r in part if _is_real(r.get(primary))]
            lines.append(f"| {lab} | {pn} | {pk} | {prate} | {_fmt(_median(vals))} | "
                         f"{_fmt(max(vals) if vals else math.nan)} |")
        lines.append("")
    done = [r for r in rows if r["status"] == "completed" and _is_real(r.get(primary))]
    worst = sorted(done, key=lambda r: -r[primary])[:10]
    lines += ["## Worst runs", "", f"Largest `{primary}` among completed runs:", "",
              "| key | seed | " + " | ".join(f"`{p}`" for p in sweep.parameters)
              + f" | {primary} |", "|---" * (3 + len(sweep.parameters)) + "|"]
    for r in worst:
        lines.append(f"| `{r['key']}` | {r['seed']} | "
                     + " | ".join(label(r[p]) for p in sweep.parameters)
                     + f" | {_fmt(r[primary])} |")
    bad = [r for r in rows if r["status"] != "completed"]
    if bad:
        lines += ["", f"Runs that did not complete ({len(bad)}; first 10):", "",
                  "| key | seed | status | error |", "|---|---|---|---|"]
        for r in bad[:10]:
            err = str(r.get("error") or "").replace("|", "\\|")[:200]
            lines.append(f"| `{r['key']}` | {r['seed']} | {r['status']} | {err} |")
    src = sweep.source or "SWEEP.toml"
    lines += ["", "## Rerun one run", "",
              "Every run is a complete scenario; write it out by its key and run it alone:", "",
              "```sh", f"pushmpc sweep {src} --out {out} --export KEY   # writes {out}/KEY.toml",
              f"pushmpc run {out}/KEY.toml", "```", ""]
    if figures:
        lines += ["## Figures", ""] + [f"![{f}]({f})" for f in figures] + [""]
    lines += ["Columns of `results.csv` and the ledger `results.sqlite` (table `runs`): key, "
              "seed, the swept fields, status, success, every summary metric, wall_time_s, "
              "error.", ""]
    return "\n".join(lines)


def _first(v: Any) -> Any:
    return v[0] if isinstance(v, list | tuple) and v else v


def _slug(path: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", path).strip("_")


def write_figures(sweep: Sweep, rows: list[dict[str, Any]], out: Path) -> list[str]:
    """``success_<field>.png`` per swept field (success rate with its interval, and the
    primary metric of every run), and ``heatmap.png`` for a two-field grid."""
    from pushmpc.viz import subplots  # no pyplot: the user's backend is left alone

    names: list[str] = []
    if not rows:
        return names
    primary = next(iter(sweep.success))
    bound = sweep.success[primary]
    for param in sweep.parameters:
        gs = groups(sweep, rows, param)
        numeric = all(x is not None for _, x, _ in gs) and param in sweep.random and \
            sweep.random[param].kind != "choice"
        xs = [x if numeric else float(i) for i, (_, x, _) in enumerate(gs)]
        fig, (a1, a2) = subplots(1, 2, figsize=(10, 3.8))
        rate, lo, hi = [], [], []
        for _, _, part in gs:
            k, n = sum(r["success"] for r in part), len(part)
            w = wilson(k, n)
            rate.append(k / n)
            lo.append(max(0.0, k / n - w[0]))
            hi.append(max(0.0, w[1] - k / n))
        a1.errorbar(xs, rate, yerr=[lo, hi], fmt="o-", capsize=4, color="tab:blue")
        a1.set_ylim(-0.03, 1.03)
        a1.set_ylabel("success rate (Wilson 95 %)")
        for i, (_, _, part) in enumerate(gs):
            x = xs[i]
            ok = [r[primary] for r in part if r["status"] == "completed"
                  and _is_real(r.get(primary))]
            if numeric:
                ok_x = [_first(r[param]) for r in part if r["status"] == "completed"
                        and _is_real(r.get(primary))]
                a2.plot(ok_x, ok, ".", color="tab:red", alpha=0.6)
            else:
                a2.plot([x] * len(ok), ok, ".", color="tab:red", alpha=0.6)
            nbad = sum(1 for r in part if r["status"] != "completed")
            if nbad:
                a2.annotate(f"{nbad} not completed", (x, 1.0), xycoords=("data", "axes fraction"),
                            ha="center", va="bottom", fontsize=8, color="k")
        a2.axhline(bound, color="k", lw=0.8, ls="--", label=f"success bound {bound:g}")
        vals = [r[primary] for r in rows if _is_real(r.get(primary))]
        if vals and min(vals) > 0:
            a2.set_yscale("log")
        a2.set_ylabel(primary)
        a2.legend(fontsize=8)
        for ax in (a1, a2):
            ax.set_xlabel(param)
            if not numeric:
                ax.set_xticks(xs, [g[0] for g in gs], rotation=20, fontsize=8)
            ax.grid(alpha=0.3)
        fig.suptitle(f"{sweep.name}: success and {primary} against {param}", fontsize=10)
        fig.tight_layout()
        name = f"success_{_slug(param)}.png"
        fig.savefig(out / name, dpi=110)
        names.append(name)
    if len(sweep.grid) == 2:
        names.append(_heatmap(sweep, rows, out, subplots))
    return names


def _heatmap(sweep: Sweep, rows: list[dict[str, Any]], out: Path, subplots: Any) -> str:
    import numpy as np

    p1, p2 = list(sweep.grid)
    l1 = [label(v) for v in sweep.grid[p1]]
    l2 = [label(v) for v in sweep.grid[p2]]
    k = np.zeros((len(l1), len(l2)))
    n = np.zeros_like(k)
    index1 = {lab: i for i, lab in enumerate(l1)}
    index2 = {lab: j for j, lab in enumerate(l2)}
    for r in rows:
        i, j = index1.get(label(r[p1])), index2.get(label(r[p2]))
        if i is not None and j is not None:
            n[i, j] += 1
            k[i, j] += r["success"]
    rate = np.divide(k, n, out=np.full_like(k, np.nan), where=n > 0)
    fig, ax = subplots(figsize=(1.2 * len(l2) + 3, 0.7 * len(l1) + 2))
    im = ax.imshow(rate, vmin=0.0, vmax=1.0, cmap="RdYlGn", aspect="auto")
    for i in range(len(l1)):
        for j in range(len(l2)):
            ax.text(j, i, f"{int(k[i, j])}/{int(n[i, j])}", ha="center", va="center", fontsize=8)
    ax.set_xticks(range(len(l2)), l2, rotation=20, fontsize=8)
    ax.set_yticks(range(len(l1)), l1, fontsize=8)
    ax.set_xlabel(p2)
    ax.set_ylabel(p1)
    fig.colorbar(im, ax=ax, label="success rate")
    ax.set_title(f"{sweep.name}: success rate", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "heatmap.png", dpi=110)
    return "heatmap.png"


def write_reports(sweep: Sweep, runs: list[RunSpec], ledger: Ledger, out: Path,
                  figures: bool = True) -> list[dict[str, Any]]:
    """Write ``results.csv``, ``summary.md`` and the figures into ``out``; returns the rows."""
    rows = report_rows(sweep, runs, ledger)
    write_csv(rows, _columns(ledger, sweep), out / "results.csv")
    names = write_figures(sweep, rows, out) if figures else []
    text = summary_markdown(sweep, rows, len(runs), out, names)
    (out / "summary.md").write_text(text)
    return rows

