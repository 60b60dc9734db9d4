"""A generated corpus of bad or extreme inputs, run through the ``pushmpc`` command line.

Run ``python benchmarks/bad_input_corpus.py [--out corpus.json] [--only CATEGORY] [--limit N]``
with the sources to measure on the path. Each case gets a fresh sandbox (a working folder with
a scenario file, user files, a ``runs/`` folder with a user file in it, an empty folder, a plain
file; ``HOME`` pointing at a sandbox folder with a file), runs ``pushmpc.cli.main(argv)`` in a
forked child exactly as the console script does (an exception that escapes ``main`` prints its
traceback, as the interpreter would; stdout/stderr go to files), and checks afterwards:

* **traceback**: ``Traceback`` on stderr;
* **deleted**: a file that existed before the run is gone or has other content;
* **non-finite JSON**: a ``.json`` file written by the run holds ``NaN``/``Infinity``;
* **hang**: the run did not end within the case's time limit (killed);
* **leftover**: a hidden temporary folder is left behind;
* the exit code, and whether stderr of a failed run has exactly one ``pushmpc:`` line.

Categories: every field of every scenario section set to bounds, just outside, zero, denormal,
tiny, huge, non-finite and wrong types (quasi-static; robot, object and MuJoCo fields on MuJoCo
too; task fields on goal tasks); malformed files (non-UTF-8, deep nesting, FIFO, device,
folder, binary, empty); scenario names; ``--out`` paths with and without ``--overwrite``;
``bench`` and ``reproduce`` arguments; SIGTERM/SIGINT mid-run; seeded random combinations.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
os.environ.setdefault("MUJOCO_GL", "egl")

import argparse  # noqa: E402
import hashlib  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import random  # noqa: E402
import re  # noqa: E402
import shutil  # noqa: E402
import signal  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import traceback  # noqa: E402
from collections import Counter  # noqa: E402
from dataclasses import MISSING, dataclass, field, fields  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

# ----------------------------------------------------------------------------- TOML writer


def toml_value(v: Any) -> str:
    """``v`` as a TOML value (inline tables and arrays; nan/inf as TOML writes them)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # JSON escapes are valid TOML basic-string escapes
    if isinstance(v, list | tuple):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(str(k))} = {toml_value(x)}"
                               for k, x in v.items()) + "}"
    raise TypeError(type(v))


def toml_doc(d: dict[str, Any]) -> str:
    return "".join(f"{json.dumps(str(k))} = {toml_value(v)}\n" for k, v in d.items())


# ----------------------------------------------------------------------------- bases

LINE = {"name": "corpus", "plant": "quasistatic", "duration": 3.0,
        "task": {"initial_error": [0.0, 0.05, 0.0, 0.0, 0.0],
                 "segments": [{"kind": "line", "length": 0.6}]}}
ARC = {"name": "corpus-arc", "plant": "quasistatic", "duration": 3.0,
       "task": {"segments": [{"kind": "line", "length": 0.1},
                             {"kind": "arc", "radius": 2.0, "angle_deg": 20.0}]}}
MUJOCO = {"name": "corpus-mj", "plant": "mujoco", "duration": 1.0,
          "task": {"initial_error": [0.0, 0.05, 0.0, 0.0, 0.0],
                   "segments": [{"kind": "line", "length": 0.3}]}}
GOAL = {"name": "corpus-goal", "plant": "quasistatic",
        "task": {"goal": [1.65, 0.15, 3.141592653589793]}}


def _deep(d: dict[str, Any]) -> dict[str, Any]:
    return json.loads(json.dumps(d))


def with_value(base: dict[str, Any], path: list[Any], value: Any) -> dict[str, Any]:
    d = _deep(base)
    cur: Any = d
    for k in path[:-1]:
        if isinstance(cur, dict):
            cur = cur.setdefault(k, {})
        else:
            cur = cur[k]
    cur[path[-1]] = value
    return d


# ----------------------------------------------------------------------------- cases


@dataclass
class Case:
    category: str
    label: str
    argv: list[str]
    scenario: str | bytes | None = None  # written to work/s.toml
    special: str = ""  # fifo, device, dir, presigterm, ...
    timeout: float = 60.0
    signal_after: float | None = None
    signal_num: int = signal.SIGTERM
    runs_twice: bool = False  # run the same argv once before (a previous pushmpc run)
    extra: dict[str, Any] = field(default_factory=dict)


def _values_for(meta: dict[str, Any], kind: str) -> list[tuple[str, Any]]:
    lo, hi = meta.get("lo"), meta.get("hi")
    vals: list[tuple[str, Any]] = []
    if lo is not None:
        vals += [("lo", lo), ("below-lo", lo - max(abs(lo) * 1e-3, 1e-9))]
        vals += [("lo+tiny", lo + max(abs(lo) * 1e-9, 5e-324))]
    if hi is not None:
        vals += [("hi", hi), ("above-hi", hi + max(abs(hi) * 1e-3, 1e-9))]
    vals += [("zero", 0.0), ("-zero", -0.0), ("denormal", 5e-324), ("1e-300", 1e-300),
             ("1e-12", 1e-12), ("-1", -1.0), ("huge", 1e300), ("-huge", -1e300),
             ("nan", math.nan), ("inf", math.inf), ("-inf", -math.inf),
             ("string", "0.5"), ("bool", True), ("list", [1.0]), ("table", {}),
             ("bigint", 10**30)]
    if kind == "int":
        vals += [("float-for-int", 20.5), ("int-one", 1), ("int-2", 2), ("int-3", 3)]
    return vals


def field_cases() -> list[Case]:
    from pushmpc.control.settings import MPCSettings
    from pushmpc.model.params import ObjectParams, RobotParams, Segment
    from pushmpc.plants.settings import MujocoSettings
    from pushmpc.scenario import TaskSpec

    out: list[Case] = []
    sections: list[tuple[str, type, list[tuple[str, dict[str, Any]]]]] = [
        ("robot", RobotParams, [("line", LINE), ("mujoco", MUJOCO)]),
        ("object", ObjectParams, [("line", LINE), ("mujoco", MUJOCO), ("goal", GOAL)]),
        ("task", TaskSpec, [("line", LINE), ("arc", ARC)]),
        ("controller", MPCSettings, [("line", LINE)]),
        ("mujoco", MujocoSettings, [("mujoco", MUJOCO)]),
    ]
    for sec, cls, bases in sections:
        for f in fields(cls):
            if f.name in ("segments", "pressure", "solver", "kind"):
                continue
            meta = dict(f.metadata)
            typ = str(f.type)
            if "bool" in typ:
                vals = [("int", 1), ("string", "true"), ("false", False)]
            elif meta.get("choices"):
                vals = [("bad-choice", "nope"), ("empty", ""), ("int", 3)]
            else:
                vals = _values_for(meta, "int" if typ == "int" else "float")
            n = meta.get("n")
            for bname, base in bases:
                if sec == "task" and f.name == "goal" and bname != "goal":
                    continue
                for vname, v in vals:
                    if n:
                        default = f.default if f.default is not MISSING else (0.0,) * n
                        if bname == "goal" and f.name == "goal":
                            default = GOAL["task"]["goal"]
                        value: Any = list(default) if default is not None else [0.0] * n
                        value[0] = v
                    else:
                        value = v
                    d = with_value(base, [sec, f.name], value)
                    out.append(Case(f"field:{sec}", f"{bname}:{sec}.{f.name}={vname}",
                                    ["run", "s.toml", "--out", "out"], toml_doc(d)))
                if n:
                    d = with_value(base, [sec, f.name], [0.0] * (n + 1))
                    out.append(Case(f"field:{sec}", f"{bname}:{sec}.{f.name}=wrong-length",
                                    ["run", "s.toml", "--out", "out"], toml_doc(d)))
    for f in fields(Segment):
        if f.name == "kind":
            continue
        for vname, v in _values_for(dict(f.metadata), "float"):
            for bname, base, idx in (("line", LINE, 0), ("arc", ARC, 1)):
                d = with_value(base, ["task", "segments", idx, f.name], v)
                out.append(Case("field:segment", f"{bname}:segments[{idx}].{f.name}={vname}",
                                ["run", "s.toml", "--out", "out"], toml_doc(d)))
    for vname, v in _values_for({"lo": 0.0, "hi": 1e5}, "float"):
        for bname, base in (("line", LINE), ("goal", GOAL)):
            d = with_value(base, ["duration"], v)
            out.append(Case("field:top", f"{bname}:duration={vname}",
                            ["run", "s.toml", "--out", "out"], toml_doc(d)))
    for ts in (0.1, 0.05, 0.003, 0.0015, 0.001, 0.25, 2.0):
        for step in (0.002, 0.003, 0.0007, 1e-5, 0.05):
            d = with_value(MUJOCO, ["controller", "Ts"], ts)
            d["mujoco"] = {"timestep": step}
            d["duration"] = max(1.0, 2 * ts)
            out.append(Case("field:mujoco-Ts", f"Ts={ts},timestep={step}",
                            ["run", "s.toml", "--out", "out"], toml_doc(d), timeout=120))
    return out


def structural_cases() -> list[Case]:
    run = ["run", "s.toml", "--out", "out"]
    good = toml_doc(LINE)
    c = [
        Case("file", "non-utf8-byte", run, good.encode() + b"# \xff\xfe\n"),
        Case("file", "latin1-name", run, good.replace('"corpus"', '"caf\u00e9"').encode(
            "latin-1")),
        Case("file", "utf8-bom", run, b"\xef\xbb\xbf" + good.encode()),
        Case("file", "utf16", run, good.encode("utf-16")),
        Case("file", "binary-garbage", run, bytes(range(256)) * 4),
        Case("file", "empty", run, ""),
        Case("file", "only-comment", run, "# nothing\n"),
        Case("file", "invalid-toml", run, "duration = \n"),
        Case("file", "nested-5000", run, "a = " + "{b = " * 5000 + "1" + "}" * 5000 + "\n"),
        Case("file", "nested-arrays-5000", run, "a = " + "[" * 5000 + "]" * 5000 + "\n"),
        Case("file", "nested-tables-5000", run,
             "[" + ".".join(["t"] * 5000) + "]\nx = 1\n"),
        Case("file", "nested-in-robot", run,
             good + "[robot]\nmass = " + "{b = " * 3000 + "1" + "}" * 3000 + "\n"),
        Case("file", "huge-line", run, "name = \"" + "x" * 2_000_000 + "\"\n"),
        Case("file", "fifo", run, None, special="fifo", timeout=15),
        Case("file", "dev-zero", ["run", "/dev/zero", "--out", "out"], None, timeout=15),
        Case("file", "dev-null", ["run", "/dev/null", "--out", "out"], None, timeout=15),
        Case("file", "dev-stdin", ["run", "/dev/stdin", "--out", "out"], None, timeout=15),
        Case("file", "directory", ["run", "data", "--out", "out"], None),
        Case("file", "missing", ["run", "nope.toml", "--out", "out"], None),
        Case("file", "nul-in-path", ["run", "s\0.toml", "--out", "out"], good),
        Case("file", "symlink-to-scenario", ["run", "link.toml", "--out", "out"], good,
             special="symlink"),
        Case("file", "unknown-top", run, toml_doc({**LINE, "colour": "red"})),
        Case("file", "unknown-deep", run, toml_doc(with_value(LINE, ["robot", "x"], 1))),
        Case("file", "seed", run, toml_doc({**LINE, "seed": 3})),
        Case("file", "task-not-table", run, toml_doc({**LINE, "task": 5})),
        Case("file", "segments-not-list", run,
             toml_doc(with_value(LINE, ["task", "segments"], {"kind": "line"}))),
        Case("file", "segments-empty", run, toml_doc(with_value(LINE, ["task", "segments"], []))),
        Case("file", "segment-not-table", run,
             toml_doc(with_value(LINE, ["task", "segments"], [1, 2]))),
        Case("file", "goal-and-segments", run,
             toml_doc(with_value(LINE, ["task", "goal"], [1.0, 0.0, 0.0]))),
        Case("file", "goal-unreachable-far", run,
             toml_doc(with_value(GOAL, ["task", "goal"], [9000.0, 9000.0, 1.0]))),
        Case("file", "goal-is-start", run,
             toml_doc(with_value(GOAL, ["task", "goal"], [0.0, 0.0, 0.0]))),
        Case("file", "goal-short-duration", run, toml_doc({**GOAL, "duration": 5.0})),
        Case("file", "goal-duration-honoured", run, toml_doc({**GOAL, "duration": 60.0})),
        Case("file", "max-iter-10", run,
             toml_doc(with_value(LINE, ["controller", "max_iter"], 10))),
        Case("file", "max-iter-10-goal", run,
             toml_doc(with_value({**GOAL, "duration": 20.0}, ["controller", "max_iter"], 10))),
        Case("file", "horizon-1", run, toml_doc(with_value(LINE, ["controller", "horizon"], 1))),
        Case("file", "object-off-bumper", run,
             toml_doc(with_value(LINE, ["task", "object_offset"], 1.5))),
        Case("file", "video-quasistatic", ["run", "s.toml", "--out", "out", "--video"], good),
        Case("file", "bad-plant-flag", ["run", "s.toml", "--out", "out", "--plant", "x"], good),
        Case("file", "no-args", ["run"], None),
        Case("file", "unknown-command", ["frobnicate"], None),
    ]
    return c


NAMES = ["..", "", ".", "a/b", "../escape", "/abs/path", "x" * 300, "nul\0name", "~", "runs",
         "-", "--out", "caf\u00e9 \u2603", "new\nline", "  spaced  ", "../../..", "a/../..",
         ".hidden", "con", "*", "a\\b", "\u202e-rtl", "x/" * 60, "$x^2$", "$\\frac{", "50%"]


def name_cases() -> list[Case]:
    out = []
    for nm in NAMES:
        d = {**LINE, "name": nm}
        out.append(Case("name", f"name={nm[:40]!r}", ["run", "s.toml"], toml_doc(d)))
        out.append(Case("name", f"name={nm[:40]!r} twice", ["run", "s.toml"], toml_doc(d),
                        runs_twice=True))
    return out


# Never "/" or a system folder here: the code measured "before" deleted whatever --out named.
OUTS = [".", "..", "../..", "@CWD", "@ROOT", "@HOME", "~", "runs", "runs/", "./runs",
        "data", "data/", "empty", "afile", "s.toml", "afile/sub", "scen", "scen/s2.toml",
        "/proc/pushmpc-x", "out\0x", "o" * 300, "deep/" * 10 + "x",
        "data/sub", "runs/other", "@HOME/..", ".", "-", "--", "runs/keep.txt", "out/../data",
        "@CWD/../work"]


def out_cases() -> list[Case]:
    res = []
    for o in OUTS:
        for flags in ([], ["--overwrite"]):
            scen = "scen/s2.toml" if o.startswith("scen") else "s.toml"
            argv = ["run", scen, "--out", o, *flags]
            res.append(Case("out", f"--out {o[:40]!r} {' '.join(flags)}", argv, toml_doc(LINE)))
    for flags in ([], ["--overwrite"]):
        res.append(Case("out", f"rerun same out {' '.join(flags)}",
                        ["run", "s.toml", "--out", "prev", *flags], toml_doc(LINE),
                        runs_twice=True))
        res.append(Case("out", f"rerun same out + user file {' '.join(flags)}",
                        ["run", "s.toml", "--out", "prev", *flags], toml_doc(LINE),
                        runs_twice=True, extra={"user_file_in_prev": True}))
        res.append(Case("out", f"forged manifest {' '.join(flags)}",
                        ["run", "s.toml", "--out", "data", *flags], toml_doc(LINE),
                        extra={"forged_manifest": True}))
    for o in (".", "..", "data", "runs", "@HOME", "scen", "afile"):
        for flags in ([], ["--overwrite"]):
            res.append(Case("out:reproduce", f"reproduce --out {o!r} {' '.join(flags)}",
                            ["reproduce", "--quick", "--plant", "quasistatic", "--out", o,
                             *flags], toml_doc(LINE), timeout=240))
    return res


def bench_cases() -> list[Case]:
    args = [["--steps", "1"], ["--steps", "0"], ["--steps", "-5"], ["--steps", "x"],
            ["--steps", "5"], ["--steps", "6"], ["--steps", "10000000"],
            ["--horizons", "1"], ["--horizons", "0"], ["--horizons", ""], ["--horizons", ","],
            ["--horizons", "2"], ["--horizons", "501"], ["--horizons", "5,,10"],
            ["--horizons", "1e3"], ["--horizons", "-3"], ["--solver", "gurobi"],
            ["--steps", "1", "--json"], ["--horizons", "2", "--steps", "7", "--json"]]
    out = []
    for a in args:
        argv = ["bench", *a]
        if "--steps" not in a:
            argv += ["--steps", "8"]
        if "--horizons" not in a:
            argv += ["--horizons", "5"]
        out.append(Case("bench", " ".join(a), argv, None, timeout=60))
    return out


def signal_cases() -> list[Case]:
    long = toml_doc({**LINE, "duration": 600.0,  # 6,001 steps: still running at 3 s
                     "task": {"segments": [{"kind": "line", "length": 100.0}]}})
    out = []
    for sig in (signal.SIGTERM, signal.SIGINT):
        for after in (0.8, 1.5, 3.0):
            out.append(Case("signal", f"{signal.Signals(sig).name} after {after} s",
                            ["run", "s.toml", "--out", "out"], long, signal_after=after,
                            signal_num=sig))
    return out


def random_cases(n: int, seed: int = 9) -> list[Case]:
    """Seeded random combinations of 2–4 perturbed fields."""
    from pushmpc.control.settings import MPCSettings
    from pushmpc.model.params import ObjectParams, RobotParams

    rng = random.Random(seed)
    pool = []
    for sec, cls in (("robot", RobotParams), ("object", ObjectParams),
                     ("controller", MPCSettings)):
        for f in fields(cls):
            meta = dict(f.metadata)
            if meta.get("lo") is not None and meta.get("hi") is not None and not meta.get("n"):
                pool.append((sec, f.name, meta, str(f.type)))
    out = []
    for i in range(n):
        base = rng.choice([LINE, ARC, MUJOCO])
        d = _deep(base)
        picks = rng.sample(pool, rng.randint(2, 4))
        for sec, name, meta, typ in picks:
            lo, hi = meta["lo"], meta["hi"]
            if typ == "int":
                v: Any = rng.choice([int(lo), int(hi), rng.randint(int(lo), min(int(hi), 60))])
            else:
                span = [lo, hi, lo + (hi - lo) * rng.random() ** 8,
                        max(lo, 1e-300), lo * (1 + 1e-9) + 1e-12]
                v = rng.choice(span)
            d.setdefault(sec, {})[name] = v
        out.append(Case("random", f"random-{i}", ["run", "s.toml", "--out", "out"],
                        toml_doc(d), timeout=90))
    return out


# ----------------------------------------------------------------------------- sandbox


def make_sandbox(root: Path, case: Case) -> Path:
    home = root / "home"
    work = root / "work"
    for d in (home, work / "runs", work / "data", work / "empty", work / "scen"):
        d.mkdir(parents=True)
    (home / ".profile").write_text("user's profile\n")
    (work / "notes.txt").write_text("user's notes\n")
    (work / "runs" / "keep.txt").write_text("user's file in runs/\n")
    (work / "data" / "a.txt").write_text("user data\n")
    (work / "afile").write_text("a plain file\n")
    if case.scenario is not None:
        blob = case.scenario.encode() if isinstance(case.scenario, str) else case.scenario
        (work / "s.toml").write_bytes(blob)
        (work / "scen" / "s2.toml").write_bytes(blob)
    if case.special == "fifo":
        os.mkfifo(work / "s.toml")
    if case.special == "symlink":
        (work / "link.toml").symlink_to(work / "s.toml")
    if case.extra.get("forged_manifest"):
        (work / "data" / ".pushmpc-manifest.json").write_text(json.dumps(
            {"pushmpc": "0.2.0", "files": ["a.txt", "../notes.txt", "/etc/hostname",
                                           "../runs/keep.txt"]}))
    return work


def snapshot(root: Path) -> dict[str, str]:
    snap = {}
    for dirpath, _dirnames, filenames in os.walk(root):
        for fn in filenames:
            p = Path(dirpath) / fn
            if p.is_fifo() or p.is_symlink():
                snap[str(p.relative_to(root))] = "special"
                continue
            snap[str(p.relative_to(root))] = hashlib.sha1(p.read_bytes()).hexdigest()
    return snap


def owned_by_pushmpc(root: Path, snap: dict[str, str]) -> set[str]:
    """Files listed, with their current SHA-256, in a pushmpc manifest (and the manifests)."""
    owned = set()
    for dirpath, _dirs, filenames in os.walk(root):
        if ".pushmpc-manifest.json" not in filenames:
            continue
        d = Path(dirpath)
        owned.add(str((d / ".pushmpc-manifest.json").relative_to(root)))
        try:
            files = json.loads((d / ".pushmpc-manifest.json").read_text()).get("files", {})
        except (OSError, ValueError, AttributeError):
            continue
        for rel, digest in files.items() if isinstance(files, dict) else ():
            p = d / rel
            if p.is_file() and hashlib.sha256(p.read_bytes()).hexdigest() == digest:
                owned.add(str(p.relative_to(root)))
    return owned


_TEMP = re.compile(r"^\..+\.[A-Za-z0-9_]{8}$")  # a mkdtemp sibling: .<name>.XXXXXXXX


def hidden_dirs(root: Path) -> set[str]:
    """Temporary output folders (``.<name>.XXXXXXXX``, ``.<name>.pushmpc-tmp.XXXXXXXX``)."""
    out = set()
    for dirpath, dirnames, _ in os.walk(root):
        for d in dirnames:
            if _TEMP.match(d):
                out.add(str((Path(dirpath) / d).relative_to(root)))
    return out


def _subst(arg: str, root: Path, work: Path) -> str:
    return arg.replace("@CWD", str(work)).replace("@ROOT", str(root)).replace(
        "@HOME", str(root / "home"))


def run_child(argv: list[str], work: Path, home: Path, timeout: float,
              signal_after: float | None, signal_num: int, log: Path) -> tuple[int, bool, float]:
    """Fork; the child runs pushmpc.cli.main(argv) as the console script would."""
    t0 = time.perf_counter()
    pid = os.fork()
    if pid == 0:  # child
        try:
            import resource

            os.setsid()
            # a background shell starts us with SIGINT ignored: give the run Python's handler
            signal.signal(signal.SIGINT, signal.default_int_handler)
            cap = 3 << 30  # a run that reads /dev/zero must not take the machine's memory
            resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
            os.chdir(work)
            os.environ["HOME"] = str(home)
            fd_out = os.open(log.with_suffix(".out"), os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
            fd_err = os.open(log.with_suffix(".err"), os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
            os.dup2(fd_out, 1)
            os.dup2(fd_err, 2)
            devnull = os.open(os.devnull, os.O_RDONLY)
            os.dup2(devnull, 0)
            from pushmpc.cli import main

            try:
                rc = main(argv)
            except SystemExit as exc:
                rc = exc.code if isinstance(exc.code, int) else 1
            except KeyboardInterrupt:
                traceback.print_exc()
                rc = 130
            except BaseException:
                traceback.print_exc()
                rc = 1
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(rc if isinstance(rc, int) else 1)
        except BaseException:
            traceback.print_exc()
            os._exit(99)
    hung = False
    sent = False
    while True:
        wpid, status = os.waitpid(pid, os.WNOHANG)
        if wpid:
            break
        el = time.perf_counter() - t0
        if signal_after is not None and not sent and el >= signal_after:
            os.kill(pid, signal_num)
            sent = True
        if el > timeout:
            hung = True
            os.killpg(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            status = -1
            break
        time.sleep(0.02)
    rc = os.waitstatus_to_exitcode(status) if status != -1 else -9
    return rc, hung, time.perf_counter() - t0


def _json_non_finite(p: Path) -> bool:
    def bad(_: str) -> Any:
        raise ValueError("non-finite")

    try:
        json.loads(p.read_text(errors="replace"), parse_constant=bad)
    except ValueError as exc:
        return "non-finite" in str(exc)
    return False


def run_case(case: Case, scratch: Path) -> dict[str, Any]:
    container = Path(tempfile.mkdtemp(dir=scratch))
    root = container / "a" / "box"  # "../.." from the working folder stays inside container
    root.mkdir(parents=True)
    logs = container / "logs"
    logs.mkdir()
    try:
        work = make_sandbox(root, case)
        home = root / "home"
        argv = [_subst(a, root, work) for a in case.argv]
        if case.runs_twice:
            run_child(argv, work, home, case.timeout, None, 0, logs / "first")
            if case.extra.get("user_file_in_prev"):
                (work / "prev").mkdir(exist_ok=True)
                (work / "prev" / "mine.txt").write_text("user's own file\n")
        before = snapshot(root)
        if "--overwrite" in argv:  # asked for: pushmpc's own earlier files may be replaced
            for k in owned_by_pushmpc(root, before):
                before.pop(k, None)
        hidden_before = hidden_dirs(root)
        rc, hung, wall = run_child(argv, work, home, case.timeout, case.signal_after,
                                   case.signal_num, logs / "run")
        try:
            err = (logs / "run.err").read_text(errors="replace")
        except OSError:  # the child could not start (its working folder was deleted)
            err = ""
        after = snapshot(root)
        deleted = sorted(k for k, h in before.items() if after.get(k) != h)
        new_json = [root / k for k in after if k.endswith(".json") and
                    (k not in before or after[k] != before[k])]
        non_finite = any(_json_non_finite(p) for p in new_json)
        leftover = sorted(hidden_dirs(root) - hidden_before)
        lines = [ln for ln in err.splitlines() if ln.strip()]
        err_lines = [ln for ln in lines if ln.startswith("pushmpc:")]
        return {"category": case.category, "label": case.label, "rc": rc, "hung": hung,
                "wall_s": round(wall, 3), "traceback": "Traceback" in err,
                "deleted": deleted, "non_finite_json": non_finite, "leftover": leftover,
                "one_line_error": rc in (0, -9) or len(err_lines) == 1,
                "stderr_tail": lines[-1][:300] if lines else ""}
    finally:
        shutil.rmtree(container, ignore_errors=True)


def all_cases(n_random: int) -> list[Case]:
    return (field_cases() + structural_cases() + name_cases() + out_cases() + bench_cases()
            + signal_cases() + random_cases(n_random))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="corpus.json")
    ap.add_argument("--only", help="run only categories starting with this")
    ap.add_argument("--grep", help="run only labels containing this")
    ap.add_argument("--limit", type=int)
    ap.add_argument("--start", type=int, default=1, help="first case number (1-based)")
    ap.add_argument("--random", type=int, default=100, help="random combination cases")
    args = ap.parse_args()
    # import what the children need once, so every fork starts warm
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot

    import pushmpc.cli
    import pushmpc.experiments.io
    import pushmpc.simulation  # noqa: F401

    cases = all_cases(args.random)
    if args.only:
        cases = [c for c in cases if c.category.startswith(args.only)]
    if args.grep:
        cases = [c for c in cases if args.grep in c.label]
    numbered = list(enumerate(cases, 1))[args.start - 1:]
    if args.limit:
        numbered = numbered[: args.limit]
    scratch = Path(tempfile.mkdtemp(prefix="pushmpc-corpus-"))
    results = []
    t0 = time.perf_counter()
    try:
        for i, c in numbered:
            r = run_case(c, scratch)
            r["n"] = i
            results.append(r)
            flag = ("TB " if r["traceback"] else "") + ("DEL " if r["deleted"] else "") + (
                "NAN " if r["non_finite_json"] else "") + ("HANG " if r["hung"] else "") + (
                "LEFT " if r["leftover"] else "")
            print(f"[{i}/{len(cases)}] rc={r['rc']:>3} {flag}{c.category} {c.label[:70]}"
                  f" :: {r['stderr_tail'][:120]}", flush=True)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    tot = {
        "cases": len(results),
        "tracebacks": sum(r["traceback"] for r in results),
        "runs_deleting_pre_existing_files": sum(bool(r["deleted"]) for r in results),
        "non_finite_json": sum(r["non_finite_json"] for r in results),
        "exit0_non_finite_json": sum(r["non_finite_json"] and r["rc"] == 0 for r in results),
        "hangs": sum(r["hung"] for r in results),
        "leftover_temp_folders": sum(bool(r["leftover"]) for r in results),
        "internal_errors_exit1": sum(r["rc"] == 1 for r in results),
        "failed_without_one_line": sum(not r["one_line_error"] for r in results),
        "exit_codes": dict(Counter(str(r["rc"]) for r in results)),
        "wall_s": round(time.perf_counter() - t0, 1),
    }
    Path(args.out).write_text(json.dumps({"totals": tot, "cases": results}, indent=1) + "\n")
    print(json.dumps(tot, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
