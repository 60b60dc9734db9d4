"""The sweep's report, table by table, against independent counts (mutation testing of
:mod:`pushmpc.sweep.report`): each swept field's groups partition the runs in the documented
order, each row of ``summary.md`` holds the counts, rate, interval and medians recomputed here,
labels are exact, and the figures exist for each field (heatmap for a two-field grid)."""

from __future__ import annotations

import math
import re
import statistics
from pathlib import Path

import pytest

from pushmpc.sweep import load_sweep
from pushmpc.sweep.report import groups, label, summary_markdown, wilson, write_figures

BASE = """
name = "tiny"
plant = "quasistatic"
duration = 2.0
[task]
initial_error = [0.02, 0.05, 0.0, 0.0, 0.0]
[[task.segments]]
kind = "line"
length = 0.4
"""

SWEEP = """
scenario = "base.toml"
seeds = 12
success = { final_position_error_m = 0.01 }
[grid]
"object.mass" = [2.5, 1.5]                       # not sorted: groups and axes sort numbers
"controller.object_feedback" = [true, false]
[random]
"sensing.delay_steps" = { choice = [2, 0, 1] }
"object.mu_pusher" = { uniform = [0.2, 0.4] }
"task.initial_error" = { scale = [0.5, 1.5] }   # a vector: binned by its first element
"""


@pytest.fixture()
def sweep(tmp_path: Path):
    (tmp_path / "base.toml").write_text(BASE)
    (tmp_path / "sweep.toml").write_text(SWEEP)
    return load_sweep(tmp_path / "sweep.toml")


def _rows(sweep, n_drop: int = 0):
    """Rows as the report builds them, with made-up outcomes: the error grows with the run
    index; every 5th run is an error with no metric; the last ``n_drop`` runs are missing."""
    rows = []
    runs = sweep.runs()
    for i, run in enumerate(runs[:len(runs) - n_drop]):
        err = 0.002 * (i % 9)  # 0 … 0.016: some above the 0.01 bound
        row = {"key": run.key, "seed": run.seed, **run.params}
        if i % 5 == 4:
            row.update(status="error", error="Boom | pipe", final_position_error_m=None)
        else:
            row.update(status="completed", error=None, final_position_error_m=err)
        row["success"] = int(row["status"] == "completed" and err <= 0.01)
        rows.append(row)
    return rows


def test_labels_are_exact() -> None:
    assert [label(v) for v in (True, False, 0.1, 3, "x", [0.5, True, [1, 2.0]])] == \
        ["true", "false", "0.1", "3", "x", "[0.5, true, [1, 2.0]]"]


def test_grid_and_choice_groups_partition_the_runs_numbers_sorted(sweep) -> None:
    """Numeric grid values and choices by value (2.5, 1.5 in the file: 1.5 first), so a
    figure's axis reads in order; booleans in the file's order."""
    rows = _rows(sweep)
    for param, order in (("object.mass", ["1.5", "2.5"]),
                         ("controller.object_feedback", ["true", "false"]),
                         ("sensing.delay_steps", None)):
        gs = groups(sweep, rows, param)
        labels = [g[0] for g in gs]
        if order is None:  # a choice of numbers: by value, of the values drawn
            order = [v for v in ("0", "1", "2") if v in {label(r[param]) for r in rows}]
        assert labels == order
        assert sorted(id(r) for g in gs for r in g[2]) == sorted(id(r) for r in rows)
        for lab, x, part in gs:
            assert part and all(label(r[param]) == lab for r in part)
            want = None if lab in ("true", "false") else float(lab)
            assert x == want and (x is None or type(x) is float)


def test_grid_groups_of_a_value_outside_the_file_sort_in_by_value(sweep) -> None:
    rows = _rows(sweep)
    rows[0] = {**rows[0], "object.mass": 9.0}  # e.g. a row of an edited sweep file
    assert [g[0] for g in groups(sweep, rows, "object.mass")] == ["1.5", "2.5", "9.0"]
    rows[0] = {**rows[0], "object.mass": 0.5}  # a number sorts in by value
    assert [g[0] for g in groups(sweep, rows, "object.mass")] == ["0.5", "1.5", "2.5"]


def test_continuous_fields_are_five_contiguous_quantile_bins(sweep) -> None:
    rows = _rows(sweep)
    gs = groups(sweep, rows, "object.mu_pusher")
    values = sorted(r["object.mu_pusher"] for r in rows)
    assert len(gs) == 5 and sum(len(g[2]) for g in gs) == len(rows) == 48
    edges = [(min(r["object.mu_pusher"] for r in g[2]), max(r["object.mu_pusher"] for r in g[2]))
             for g in gs]
    # 12 distinct draws (one per seed, 4 grid points each) cut at floor(b·12/5) = 0 2 4 7 9 12
    assert [len(g[2]) for g in gs] == [8, 8, 12, 8, 12]
    assert edges[0][0] == values[0] and edges[-1][1] == values[-1]
    assert all(edges[i][1] < edges[i + 1][0] for i in range(4))  # sorted, disjoint
    for (lab, x, _), (lo, hi) in zip(gs, edges, strict=True):
        assert lab == f"{lo:.4g} – {hi:.4g}" and x == pytest.approx(0.5 * (lo + hi), abs=0)
    vec = groups(sweep, rows, "task.initial_error")
    assert len(vec) == 5 and all(g[0].endswith(" (first element)") for g in vec)
    firsts = sorted(r["task.initial_error"][0] for r in rows)
    assert vec[0][1] == pytest.approx(0.5 * (firsts[0] + firsts[7]), abs=0)  # 2 draws × 4
    few = [{**r, "object.mu_pusher": [0.3, 0.25][i % 2]} for i, r in enumerate(rows)]
    gs = groups(sweep, few, "object.mu_pusher")  # ≤ 5 distinct values: one group each
    assert [(g[0], g[1], len(g[2])) for g in gs] == [("0.25", 0.25, 24), ("0.3", 0.3, 24)]


def _table(md: str, param: str) -> list[list[str]]:
    block = md.split(f"## `{param}`", 1)[1].split("\n## ", 1)[0]
    return [[c.strip() for c in line.strip("|").split("|")]
            for line in block.splitlines() if line.startswith("| ") and "---" not in line][1:]


def test_summary_rows_hold_the_recomputed_counts_rates_and_medians(sweep, tmp_path) -> None:
    rows = _rows(sweep, n_drop=2)
    md = summary_markdown(sweep, rows, len(sweep.runs()), tmp_path / "out", [])
    k, n = sum(r["success"] for r in rows), len(rows)
    lo, hi = wilson(k, n)
    assert f"**{k}/{n} = {100 * k / n:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}]**" in md
    n_err = sum(r["status"] == "error" for r in rows)
    assert (f"{len(sweep.runs())} runs: {n} in the ledger ({n - n_err} completed, {n_err} error, "
            "0 failed), 2 not run yet.") in md
    for param in sweep.parameters:
        table = _table(md, param)
        gs = groups(sweep, rows, param)
        assert [t[0] for t in table] == [g[0] for g in gs]
        for t, (_, _, part) in zip(table, gs, strict=True):
            pk = sum(r["success"] for r in part)
            vals = [r["final_position_error_m"] for r in part
                    if r["final_position_error_m"] is not None]
            plo, phi = wilson(pk, len(part))
            assert t[1:4] == [str(len(part)), str(pk),
                              f"{100 * pk / len(part):.1f} % [{100 * plo:.1f}, {100 * phi:.1f}]"]
            assert t[4] == f"{statistics.median(vals):.4g}" and t[5] == f"{max(vals):.4g}"
    kind = {"object.mass": "grid", "sensing.delay_steps": "random, choice",
            "object.mu_pusher": "random, uniform"}
    for param, k_ in kind.items():
        assert f"## `{param}` ({k_})" in md


def test_worst_runs_and_failures_are_listed_with_their_keys(sweep, tmp_path) -> None:
    rows = _rows(sweep)
    md = summary_markdown(sweep, rows, len(rows), tmp_path / "out", ["a.png"])
    worst = md.split("## Worst runs", 1)[1].split("\n\n", 3)[2].splitlines()[2:]
    done = sorted((r for r in rows if r["status"] == "completed"),
                  key=lambda r: -r["final_position_error_m"])[:10]
    assert [re.match(r"\| `([0-9a-f]+)`", w).group(1) for w in worst] == [r["key"] for r in done]
    assert worst[0].endswith(f"| {done[0]['final_position_error_m']:.4g} |")
    bad = [r for r in rows if r["status"] != "completed"]
    assert f"Runs that did not complete ({len(bad)}; first 10):" in md
    assert md.count("Boom \\| pipe") == min(10, len(bad))  # a | in an error is escaped
    assert "![a.png](a.png)" in md and "not run yet" not in md


def test_a_success_metric_no_run_reports_is_said(sweep, tmp_path) -> None:
    rows = [{k: v for k, v in r.items() if k != "final_position_error_m"} for r in _rows(sweep)]
    md = summary_markdown(sweep, rows, len(rows), tmp_path, [])
    assert "Note: no run reports final_position_error_m; no run can succeed." in md
    assert "Note:" not in summary_markdown(sweep, _rows(sweep), len(rows), tmp_path, [])


def test_one_figure_per_field_and_a_heatmap_for_two_grid_fields(sweep, tmp_path) -> None:
    names = write_figures(sweep, _rows(sweep), tmp_path)
    assert names == ["success_object_mass.png", "success_controller_object_feedback.png",
                     "success_sensing_delay_steps.png", "success_object_mu_pusher.png",
                     "success_task_initial_error.png", "heatmap.png"]
    assert all((tmp_path / n).read_bytes()[:4] == b"\x89PNG" for n in names)
    assert write_figures(sweep, [], tmp_path / "none") == []
    assert not math.isnan(wilson(0, 1)[1])


def test_summary_is_well_formed_markdown_and_names_the_criterion(tmp_path: Path) -> None:
    """Every table: a blank line before it, header, separator and rows of one width; every
    heading between blank lines; the success criterion, the rerun commands and figures."""
    (tmp_path / "base.toml").write_text(BASE)
    (tmp_path / "s.toml").write_text(SWEEP.replace(
        "success = { final_position_error_m = 0.01 }",
        "success = { final_position_error_m = 0.01, max_lateral_slip_m = 0.05 }"))
    sw = load_sweep(tmp_path / "s.toml")
    rows = _rows(sw)
    for i, r in enumerate(rows):
        r["max_lateral_slip_m"] = 0.01
        if i < 12:
            r.update(status="failed", error="x" * 300, final_position_error_m=None, success=0)
    md = summary_markdown(sw, rows, len(rows), tmp_path / "o", ["success_a.png", "heatmap.png"])
    lines = md.split("\n")
    assert ("**Success** = status `completed` and `final_position_error_m` ≤ 0.01 and "
            "`max_lateral_slip_m` ≤ 0.05.") in md
    i = 0
    while i < len(lines):
        if lines[i].startswith("#"):
            assert lines[i + 1] == "" and (i == 0 or lines[i - 1] == ""), lines[i]
        if lines[i].startswith("|"):
            assert lines[i - 1] == "", lines[i]
            j = i
            while j < len(lines) and lines[j].startswith("|"):
                j += 1
            widths = {line.count("|") - line.count("\\|") for line in lines[i:j]}
            assert len(widths) == 1 and j - i >= 2, lines[i:j]
            assert set(lines[i + 1]) <= {"|", "-"}
            i = j
        i += 1
    fails = [x for x in lines if x.startswith("| `") and "| failed |" in x]
    assert len(fails) == 10 and all(x.endswith("| " + "x" * 200 + " |") for x in fails)
    n_bad = sum(r["status"] != "completed" for r in rows)
    assert n_bad > 10 and f"Runs that did not complete ({n_bad}; first 10):" in md
    src = str(tmp_path / "s.toml")
    assert (f"pushmpc sweep {src} --out {tmp_path / 'o'} --export KEY   # writes "
            f"{tmp_path / 'o'}/KEY.toml\npushmpc run {tmp_path / 'o'}/KEY.toml\n```") in md
    assert "## Figures\n\n![success_a.png](success_a.png)\n![heatmap.png](heatmap.png)\n" in md
    assert md.startswith(f"# Sweep `{sw.name}`\n\nScenario `{sw.scenario_path}`, 12 seed(s)")
    worst = next(x for x in lines if x.startswith("| `") and x.count("|") == 3 + 5 + 1)
    key = worst.split("`")[1]
    row = next(r for r in rows if r["key"] == key)
    assert worst == (f"| `{key}` | {row['seed']} | " + " | ".join(label(row[p]) for p in
                     sw.parameters) + f" | {row['final_position_error_m']:.4g} |")
    sw.source = ""
    assert "pushmpc sweep SWEEP.toml --out" in summary_markdown(sw, rows, len(rows), tmp_path,
                                                                  [])


def test_write_reports_csv_header_and_no_figures(tmp_path: Path) -> None:
    from pushmpc.sweep import Ledger
    from pushmpc.sweep.report import write_reports

    (tmp_path / "base.toml").write_text(BASE)
    (tmp_path / "s.toml").write_text(SWEEP)
    sw = load_sweep(tmp_path / "s.toml")
    runs = sw.runs()
    with Ledger(tmp_path / "results.sqlite", sw.parameters) as led:
        for r in runs[:5]:
            led.record({"key": r.key, "seed": r.seed, "status": "completed",
                        "wall_time_s": 0.5, "final_position_error_m": 0.001,
                        "max_lateral_slip_m": 0.002, **{p: r.params[p] for p in sw.parameters}})
        rows = write_reports(sw, runs, led, tmp_path, figures=False)
    assert len(rows) == 5 and all(r["success"] == 1 for r in rows)
    header = (tmp_path / "results.csv").read_text().splitlines()[0].split(",")
    assert header == ["key", "seed", *sw.parameters, "status", "success",
                      "final_position_error_m", "max_lateral_slip_m", "wall_time_s", "error"]
    assert not list(tmp_path.glob("*.png"))
    md = (tmp_path / "summary.md").read_text()
    assert "## Figures" not in md and f"--out {tmp_path} --export KEY" in md


@pytest.fixture()
def drawn(monkeypatch):
    """The figures ``write_figures`` saves (kept after it closes them)."""
    from matplotlib.figure import Figure

    figs: list[Figure] = []
    real = Figure.savefig

    def savefig(self, *args, **kwargs):
        figs.append(self)
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", savefig)
    return figs


def test_the_figures_plot_the_reported_numbers(sweep, tmp_path, drawn) -> None:
    """Each field's figure: success rate per group with its Wilson interval (left), every
    completed run's metric at its value (right, log scale), the bound, the failures counted;
    the heatmap's cells are the grid's success rates and counts, first field down."""
    import numpy as np

    rows = _rows(sweep)
    names = write_figures(sweep, rows, tmp_path)
    assert len(drawn) == len(names) == 6
    for param, fig in zip(sweep.parameters, drawn, strict=False):
        a1, a2 = fig.axes[:2]
        gs = groups(sweep, rows, param)
        rates = [sum(r["success"] for r in g[2]) / len(g[2]) for g in gs]
        line = a1.get_lines()[0]
        assert np.allclose(line.get_ydata(), rates)
        numeric = param in ("object.mu_pusher", "task.initial_error")
        xs = [g[1] for g in gs] if numeric else list(range(len(gs)))
        assert np.allclose(line.get_xdata(), xs)
        (bars,) = [c for c in a1.collections if len(c.get_segments()) == len(gs)]
        for seg, g in zip(bars.get_segments(), gs, strict=True):  # the interval contains p̂
            assert np.allclose(sorted(seg[:, 1]), wilson(sum(r["success"] for r in g[2]),
                                                         len(g[2])))
        pts = [ln for ln in a2.get_lines() if ln.get_linestyle() == "None"]
        ys = sorted(float(y) for ln in pts for y in ln.get_ydata())
        done = sorted(r["final_position_error_m"] for r in rows if r["status"] == "completed")
        assert np.allclose(ys, done)
        if numeric:
            pairs = sorted((float(x), float(y)) for ln in pts
                           for x, y in zip(ln.get_xdata(), ln.get_ydata(), strict=True))
            want = sorted((float(np.ravel([r[param]])[0]), r["final_position_error_m"])
                          for r in rows if r["status"] == "completed")
            assert np.allclose(pairs, want)
        else:
            assert [t.get_text() for t in a1.get_xticklabels()] == [g[0] for g in gs]
        bound = [ln for ln in a2.get_lines() if ln.get_linestyle() == "--"]
        assert len(bound) == 1 and np.allclose(bound[0].get_ydata(), 0.01)
        notes = sorted(t.get_text() for t in a2.texts)
        want_notes = sorted(f"{sum(r['status'] != 'completed' for r in g[2])} not completed"
                            for g in gs if any(r["status"] != "completed" for r in g[2]))
        assert notes == want_notes
        assert a2.get_yscale() == ("linear" if min(done) <= 0 else "log")
        assert a1.get_xlabel() == param and a2.get_ylabel() == "final_position_error_m"
    heat = drawn[-1].axes[0]
    masses, fbs = [2.5, 1.5], [True, False]
    want = np.array([[np.mean([r["success"] for r in rows if r["object.mass"] == m
                               and r["controller.object_feedback"] == f]) for f in fbs]
                     for m in masses])
    assert np.allclose(heat.images[0].get_array(), want)
    counts = [[f"{sum(r['success'] for r in rows if r['object.mass'] == m and r['controller.object_feedback'] == f)}"  # noqa: E501
               f"/{sum(1 for r in rows if r['object.mass'] == m and r['controller.object_feedback'] == f)}"  # noqa: E501
               for f in fbs] for m in masses]
    assert sorted(t.get_text() for t in heat.texts) == sorted(c for row in counts for c in row)
    for t in heat.texts:
        j, i = (round(v) for v in t.get_position())
        assert t.get_text() == counts[i][j]
    assert [t.get_text() for t in heat.get_yticklabels()] == ["2.5", "1.5"]
    assert [t.get_text() for t in heat.get_xticklabels()] == ["true", "false"]
    assert heat.get_ylabel() == "object.mass" and heat.get_xlabel() == \
        "controller.object_feedback"


def test_wilson_bounds_formats_and_file_names() -> None:
    from pushmpc.sweep.report import _fmt, _slug

    for n in range(1, 400):  # the interval stays in [0, 1] exactly and contains k/n
        assert wilson(n, n)[1] <= 1.0 and wilson(0, n)[0] >= 0.0
        lo, hi = wilson(n // 3, n)
        assert lo <= (n // 3) / n <= hi
    assert wilson(0, 0) == (0.0, 1.0)
    assert [_fmt(x) for x in (None, math.inf, -math.inf, math.nan, True, "x", 0.00123456, 7)] \
        == ["—"] * 6 + ["0.001235", "7"]
    assert _slug("task.initial_error[1]") == "task_initial_error_1"
    assert _slug("controller.Ts") == "controller_Ts"


def test_rows_missing_from_the_ledger_are_skipped_not_the_rest(sweep, tmp_path) -> None:
    from pushmpc.sweep import Ledger
    from pushmpc.sweep.report import report_rows

    runs = sweep.runs()
    with Ledger(tmp_path / "r.sqlite", sweep.parameters) as led:
        for r in runs[1::2]:
            led.record({"key": r.key, "seed": r.seed, "status": "failed",
                        "final_position_error_m": 0.001})
        rows = report_rows(sweep, runs, led)
    assert [r["key"] for r in rows] == [r.key for r in runs[1::2]]
    assert all(r["success"] == 0 for r in rows)  # a failed run never succeeds, whatever its error
    assert summary_markdown(sweep, [], len(runs), tmp_path, []).count("**0/0 = — [0.0, 100.0]**")


def test_figures_of_partial_sweeps(sweep, tmp_path, drawn) -> None:
    """A grid cell with no run is blank (NaN, 0/0) on the fixed 0–1 colour scale; a run that
    did not complete is not plotted even if it has a metric; all-positive errors get a log
    axis; rows of values not in the file are left out of the heatmap."""
    import numpy as np

    rows = [r for r in _rows(sweep) if not (r["object.mass"] == 1.5
                                            and r["controller.object_feedback"] is False)]
    for r in rows:
        if r["final_position_error_m"] is not None:
            r["final_position_error_m"] += 0.001
    rows[0] = {**rows[0], "status": "failed", "final_position_error_m": 5.0, "success": 0}
    rows.append({**rows[1], "key": "x", "object.mass": 9.0})
    write_figures(sweep, rows, tmp_path)
    heat = drawn[-1].axes[0]
    img = heat.images[0]
    assert img.get_clim() == (0.0, 1.0)
    rate = np.ma.getdata(img.get_array())
    assert np.isnan(rate[1, 1]) and not np.isnan(rate[0, 0])
    cell = {tuple(round(v) for v in t.get_position()): t.get_text() for t in heat.texts}
    assert cell[(1, 1)] == "0/0"
    assert sum(int(t.split("/")[1]) for t in cell.values()) == len(rows) - 1
    a2 = drawn[0].axes[1]
    ys = [float(y) for ln in a2.get_lines() if ln.get_linestyle() == "None"
          for y in ln.get_ydata()]
    assert 5.0 not in ys and a2.get_yscale() == "log"
    for fig, param in zip(drawn, sweep.parameters, strict=False):
        assert fig.texts[0].get_text() == (f"{sweep.name}: success and "
                                           f"final_position_error_m against {param}")
        assert fig.axes[1].get_legend().get_texts()[0].get_text() == "success bound 0.01"
        for t in fig.axes[1].texts:
            assert t.xy[1] == 1.0  # just above the plot
    assert heat.get_title() == f"{sweep.name}: success rate"
    assert drawn[-1].axes[1].get_ylabel() == "success rate"  # the colour bar
    cats = drawn[0].axes[1]  # object.mass: points at their group's position
    for ln in (ln for ln in cats.get_lines() if ln.get_linestyle() == "None"):
        assert len(set(ln.get_xdata())) == 1 and ln.get_xdata()[0] in (0.0, 1.0, 2.0)


def test_one_run_cells_fixed_axes_and_no_warnings(sweep, tmp_path, drawn) -> None:
    """A grid cell with one run shows its rate (not blank); the success axis is the same 0–1
    scale on every figure; nothing warns (an empty cell is NaN by construction, not 0/0)."""
    import warnings

    import numpy as np

    rows = _rows(sweep)
    keep = next(r for r in rows if r["object.mass"] == 2.5
                and r["controller.object_feedback"] is True)
    rows = [r for r in rows if not (r["object.mass"] == 2.5
                                    and r["controller.object_feedback"] is True)]
    rows = [*rows, keep]
    rows = [r for r in rows if not (r["object.mass"] == 1.5
                                    and r["controller.object_feedback"] is False)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        write_figures(sweep, rows, tmp_path)
    rate = np.ma.getdata(drawn[-1].axes[0].images[0].get_array())
    assert rate[0, 0] == keep["success"] and np.isnan(rate[1, 1])
    for fig in drawn[:-1]:
        assert fig.axes[0].get_ylim() == (-0.03, 1.03)
        assert fig.axes[0].get_ylabel() == "success rate (Wilson 95 %)"


def test_write_reports_lists_the_figures_it_drew(sweep, tmp_path) -> None:
    from pushmpc.sweep import Ledger
    from pushmpc.sweep.report import write_reports

    runs = sweep.runs()
    with Ledger(tmp_path / "results.sqlite", sweep.parameters) as led:
        for r in runs[:6]:
            led.record({"key": r.key, "seed": r.seed, "status": "completed",
                        "final_position_error_m": 0.002, **r.params})
        write_reports(sweep, runs, led, tmp_path)
    md = (tmp_path / "summary.md").read_text()
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    assert len(pngs) == 6 and all(f"![{n}]({n})" in md for n in pngs)
