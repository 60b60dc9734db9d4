"""Figures in the paper's style: planar paths, the object's lateral position in Σ_r."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Polygon

from pushmpc.geometry import box_corners

__all__ = ["plot_lateral", "plot_paths"]

ROBOT_C, OBJECT_C, REF_C = "tab:blue", "tab:red", "goldenrod"


def _outlines(ax: Any, log: dict[str, Any], size: tuple[float, float], robot_len: float,
              robot_w: float, n: int = 6) -> None:
    idx = np.linspace(0, len(log["t"]) - 1, n).astype(int)
    for i in idx:
        rp = (log["robot_x"][i], log["robot_y"][i], log["robot_theta"][i])
        op = (log["obj_x"][i], log["obj_y"][i], log["obj_theta"][i])
        ax.add_patch(Polygon(box_corners(rp, robot_len, robot_w), closed=True, fill=False,
                             ec=ROBOT_C, lw=0.6, alpha=0.5))
        ax.add_patch(Polygon(box_corners(op, *size), closed=True, fill=False, ec=OBJECT_C,
                             lw=0.6, alpha=0.5))


def plot_paths(log: dict[str, Any], path: str | Path, *, size: tuple[float, float],
               title: str = "", robot_size: tuple[float, float] = (0.455, 0.381),
               extra: Sequence[tuple[str, Any]] = ()) -> None:
    """Robot (blue), object (red) and object reference (yellow) paths in the plane [m]."""
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=120)
    ax.plot(log["ref_obj_x"], log["ref_obj_y"], color=REF_C, lw=2.5, label="reference (object)")
    ax.plot(log["robot_x"], log["robot_y"], color=ROBOT_C, lw=1.2, label="robot")
    ax.plot(log["obj_x"], log["obj_y"], color=OBJECT_C, lw=1.2, label="object")
    for label, xy in extra:
        ax.plot(xy[:, 0], xy[:, 1], ls="--", lw=0.8, label=label)
    _outlines(ax, log, size, *robot_size)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, lw=0.3)
    ax.legend(loc="best", fontsize=8)
    if title:
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def plot_lateral(runs: Sequence[tuple[str, dict[str, Any]]], path: str | Path,
                 title: str = "") -> None:
    """The object's y position in Σ_r over time for several runs (paper's Fig. "ypos")."""
    fig, ax = plt.subplots(figsize=(7, 3.2), dpi=120)
    for label, log in runs:
        ax.plot(log["t"], log["rel_y"], lw=1.2, label=label)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("object y in Σ_r [m]")
    ax.grid(True, lw=0.3)
    ax.legend(loc="best", fontsize=8)
    if title:
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
