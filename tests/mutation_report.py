"""Mutation score per module from mutmut's results (``make mutation`` runs this after mutmut).

Reads ``mutants/**/*.py.meta`` (mutmut's verdicts) and ``tests/mutation_equivalent.toml`` (the
surviving mutants that are equivalent to the original, each with its reason, recognised by the
lines it changes, so the list survives renumbering). Prints one table row per module:

    score = detected / (mutants − equivalent),  detected = killed + timed out or crashed

and every surviving mutant that is not documented as equivalent, with its diff. Exits 1 when a
module scores below ``--min-score`` (default 90 %) or a mutant was not checked.
Usage: ``python tests/mutation_report.py [--min-score 90] [--markdown FILE]``.
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import re
import sys
import tomllib
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
KILLED = {1, 3}
TIMEOUT = {36, 24, -24, 152, 255, -9, -11}  # timed out or crashed (SIGKILL, SIGSEGV)
SURVIVED = {0}
NO_TESTS = {5, 33}


def mutant_changes(name: str, src: Path) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The lines a mutant removes and adds (stripped), from mutmut's own diff."""
    from mutmut.mutation.diff_apply import get_diff_for_mutant

    diff = get_diff_for_mutant(name, path=src).splitlines()
    old = tuple(x[1:].strip() for x in diff if x.startswith("-") and not x.startswith("---"))
    new = tuple(x[1:].strip() for x in diff if x.startswith("+") and not x.startswith("+++"))
    return old, new


def load_equivalents(path: Path) -> list[dict[str, str]]:
    return tomllib.loads(path.read_text("utf-8")).get("equivalent", [])


def matches(eq: dict, module: str, old: tuple[str, ...], new: tuple[str, ...]) -> bool:
    """An entry names its module (a glob) and either the exact line before and after
    (``old``, ``new``) or a class of mutations: a regex ``pattern`` in the old line and the
    ``replacements`` (templates with its groups) that the mutant may have put there, or
    ``case_only``: the line with only the case of its letters changed (on lines matching
    ``pattern`` if given)."""
    if not fnmatch.fnmatch(module, eq["module"]) or len(old) != 1 or len(new) != 1:
        return False
    if eq.get("case_only"):  # the line with only its letters' case changed (where pattern is)
        return (old[0] != new[0] and old[0].lower() == new[0].lower()
                and re.search(eq.get("pattern", ""), old[0]) is not None)
    if "pattern" in eq:
        if not re.search(eq["pattern"], old[0]):
            return False
        # the mutant changes one occurrence of the pattern: try each in turn
        for m in re.finditer(eq["pattern"], old[0]):
            for rep in eq["replacements"]:
                if old[0][:m.start()] + m.expand(rep) + old[0][m.end():] == new[0]:
                    return True
        return False
    return old[0] == eq["old"].strip() and new[0] == eq["new"].strip()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--min-score", type=float, default=90.0)
    ap.add_argument("--markdown", type=Path, help="also write the table and lists here")
    args = ap.parse_args(argv)
    import os

    os.chdir(ROOT)  # mutmut's paths are relative to the project root
    equivalents = load_equivalents(ROOT / "tests" / "mutation_equivalent.toml")
    used = [0] * len(equivalents)
    rows, open_survivors, equivalent_found = [], [], []
    unchecked = 0
    metas = sorted((ROOT / "mutants" / "src").rglob("*.py.meta"))
    if not metas:
        print("no mutmut results under mutants/: run `make mutation`", file=sys.stderr)
        return 1
    for meta in metas:
        codes = json.loads(meta.read_text())["exit_code_by_key"]
        if not codes:
            continue
        src = meta.relative_to(ROOT / "mutants").with_suffix("")
        module = ".".join(src.with_suffix("").parts[1:])
        count: dict[str, int] = defaultdict(int)
        for name, code in sorted(codes.items()):
            if code is None:
                unchecked += 1
                count["unchecked"] += 1
            elif code in KILLED:
                count["killed"] += 1
            elif code in TIMEOUT:
                count["timeout"] += 1
            elif code in SURVIVED | NO_TESTS:
                old, new = mutant_changes(name, src)
                hit = next((i for i, eq in enumerate(equivalents)
                            if matches(eq, module, old, new)), None)
                if hit is not None:
                    used[hit] += 1
                    count["equivalent"] += 1
                    reason = " ".join(equivalents[hit]["reason"].split())
                    equivalent_found.append((module, name, old, new, reason))
                else:
                    count["survived" if code in SURVIVED else "no tests"] += 1
                    open_survivors.append((module, name, old, new))
            else:
                count["other"] += 1
                open_survivors.append((module, name, ("exit code",), (str(code),)))
        total = len(codes)
        detected = count["killed"] + count["timeout"]
        denom = total - count["equivalent"]
        score = 100.0 * detected / denom if denom else 100.0
        rows.append((module, total, count, score))

    out = ["| module | mutants | killed | timeout | equivalent | survived | no tests | score |"
           " raw |", "|---|---|---|---|---|---|---|---|---|"]
    for module, total, c, score in rows:
        raw = 100.0 * (c["killed"] + c["timeout"]) / total
        out.append(f"| `{module}` | {total} | {c['killed']} | {c['timeout']} | "
                   f"{c['equivalent']} | {c['survived'] + c['other']} | {c['no tests']} | "
                   f"{score:.1f} % | {raw:.1f} % |")
    n_all = sum(t for _, t, _, _ in rows)
    d_all = sum(c["killed"] + c["timeout"] for _, _, c, _ in rows)
    e_all = sum(c["equivalent"] for _, _, c, _ in rows)
    out.append(f"| all | {n_all} | | | {e_all} | | | {100.0 * d_all / (n_all - e_all):.1f} % | "
               f"{100.0 * d_all / n_all:.1f} % |")
    if equivalent_found:
        out += ["", "Equivalent mutants by entry of tests/mutation_equivalent.toml:", "",
                "| module | change | mutants | why equivalent |", "|---|---|---|---|"]
        for eq, n in zip(equivalents, used, strict=True):
            if n:
                if "old" in eq:
                    change = f"`{eq['old']}` → `{eq['new']}`"
                elif eq.get("case_only"):
                    change = "the letters' case only" + (f", where `{eq['pattern']}`"
                                                         if "pattern" in eq else "")
                else:
                    change = (f"pattern `{eq['pattern']}`, {len(eq['replacements'])} "
                              "variants")
                change = change.replace("|", "\\|")
                why = " ".join(eq["reason"].split()).replace("|", "\\|")
                out.append(f"| `{eq['module']}` | {change} | {n} | {why} |")
        out += ["", "Each equivalent mutant:", ""]
        for _module, name, old, new, reason in equivalent_found:
            out.append(f"- `{name}`: `{' '.join(old)}` → `{' '.join(new)}` — {reason}")
    if open_survivors:
        out += ["", "Surviving mutants not documented as equivalent:", ""]
        for _module, name, old, new in open_survivors:
            out.append(f"- `{name}`: `{' '.join(old)}` → `{' '.join(new)}`")
    stale = [eq for eq, n in zip(equivalents, used, strict=True) if n == 0]
    if stale:
        out += ["", f"{len(stale)} documented equivalent(s) matched no surviving mutant "
                "(the code changed, or the mutant is now killed):"]
        out += [f"- {eq['module']}: `{eq.get('old', eq.get('pattern'))}` → "
                f"`{eq.get('new', eq.get('replacements'))}`" for eq in stale]
    text = "\n".join(out) + "\n"
    print(text)
    if args.markdown:
        args.markdown.write_text(text, encoding="utf-8")
    low = [m for m, _, _, s in rows if s < args.min_score]
    if unchecked:
        print(f"{unchecked} mutant(s) not checked: the run was interrupted", file=sys.stderr)
    if low:
        print(f"below {args.min_score:g} %: {', '.join(low)}", file=sys.stderr)
    return 1 if low or unchecked else 0


if __name__ == "__main__":
    sys.exit(main())
