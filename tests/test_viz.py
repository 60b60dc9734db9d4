"""pushmpc.viz leaves matplotlib's backend alone (#21): importing it in a notebook kept the
user's backend only if it was Agg; the figures are still written with no display."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

PROBE = """
import sys
import matplotlib
before = matplotlib.get_backend()
import numpy as np
import pushmpc.viz as viz
after_import = matplotlib.get_backend()
t = np.linspace(0.0, 1.0, 11)
viz.plot_lateral([("run", {"t": t, "rel_y": 0.01 * t})], sys.argv[1], title="y")
print(before, after_import, matplotlib.get_backend())
"""


def test_import_keeps_the_backend_and_figures_are_written(tmp_path: Path) -> None:
    out = tmp_path / "lateral.png"
    env = {**os.environ, "MPLBACKEND": "svg", "MPLCONFIGDIR": str(tmp_path / "mpl")}
    env.pop("DISPLAY", None)
    done = subprocess.run([sys.executable, "-c", PROBE, str(out)], env=env, capture_output=True,
                          text=True, timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    before, after_import, after_plot = done.stdout.split()
    assert before == "svg"
    assert after_import == before and after_plot == before
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
