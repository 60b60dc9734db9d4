"""Timings of plan_robot_path: open room, cluttered 4x4 m rooms, deadline."""
import math
import statistics
import time

import numpy as np

from pushmpc.model.params import RobotParams
from pushmpc.planning.pushes import FACES, face_geometry
from pushmpc.planning.robot_paths import plan_robot_path
from pushmpc.planning.workspace import Workspace

R, SIZE = RobotParams(), (0.3, 0.3)
def contact(o, f):
    a, d, _ = face_geometry(f, SIZE, R.bumper_offset); p = o[2] + a
    return np.array([o[0] - d*math.cos(p), o[1] - d*math.sin(p), p])
def run(o, f0, f1, ws, **kw):
    st = {}; t = time.perf_counter()
    rp = plan_robot_path(contact(o, f0), o, SIZE, f1, R, ws, stats=st, **kw)
    return (time.perf_counter() - t) * 1e3, rp, st
o = np.array([0.1, -0.2, 0.4]); ws = Workspace(bounds=(-2, -2, 2, 2))
run(o, "rear", "left", ws)
ts = [run(o, "rear", f, ws)[0] for f in ("left", "right") for _ in range(5)]
print(f"open room (rear->left/right): median {statistics.median(ts):.1f} ms, max {max(ts):.1f}")
rng = np.random.default_rng(3); ts = []; found = 0; exps = []
for n in range(20):
    o = np.array([*rng.uniform(-0.8, 0.8, 2), rng.uniform(-3, 3)]); obs = []
    while len(obs) < 4:
        c = rng.uniform(-1.8, 1.8, 2); h = rng.uniform(0.1, 0.25)
        if np.hypot(*(c - o[:2])) > 0.75:
            obs.append(((c[0]-h, c[1]-h), (c[0]+h, c[1]-h), (c[0]+h, c[1]+h), (c[0]-h, c[1]+h)))
    f = list(FACES); dt, rp, st = run(o, f[n % 4], f[(n + 2) % 4], Workspace(bounds=(-2, -2, 2, 2), obstacles=tuple(obs)))
    ts.append(dt); found += rp is not None; exps.append(st["expansions"])
print(f"cluttered 4x4 m (opposite face, 4 obstacles), 20 rooms: median {statistics.median(ts):.0f} ms, "
      f"90% {sorted(ts)[17]:.0f} ms, found {found}/20, median expansions {statistics.median(exps)}")
from pushmpc.planning.workspace import Workspace as W

o = np.array([0.2, 0.1, 0.35]); c, s = math.cos(o[2]), math.sin(o[2])
sq = lambda x, y, h: ((x-h, y-h), (x+h, y-h), (x+h, y+h), (x-h, y+h))
blk = W(bounds=(-2.1, -1.8, 2.4, 2.0), obstacles=(sq(o[0] - s*0.62, o[1] + c*0.62, 0.07), sq(o[0] + s*0.62, o[1] - c*0.62, 0.07)))
for budget in (0.0, 0.01, 0.05):
    t = time.perf_counter(); rp = plan_robot_path(contact(o, "rear"), o, SIZE, "front", R, blk, deadline=time.perf_counter() + budget)
    print(f"deadline +{budget*1e3:.0f} ms: returned after {(time.perf_counter()-t)*1e3:.1f} ms, found={rp is not None}")
dt, rp, st = run(o, "rear", "front", blk)
print(f"blocked-circle case: {dt:.0f} ms, {st['expansions']} expansions, duration {rp.duration:.1f} s")
