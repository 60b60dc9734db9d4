"""Figures in the paper's style: planar paths, the object's lateral position in Σ_r."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Polygon
from numpy.typing import ArrayLike

from pushmpc.geometry import box_corners
from pushmpc.model.params import RobotParams

__all__ = ["plot_lateral", "plot_manipulation", "plot_no_plan", "plot_paths"]

ROBOT_C, OBJECT_C, REF_C = "tab:blue", "tab:red", "goldenrod"


def subplots(nrows: int = 1, ncols: int = 1, **fig_kw: Any) -> tuple[Figure, Any]:
    """A figure and its axes, like ``pyplot.subplots`` but with no pyplot state: the figure is
    a plain :class:`~matplotlib.figure.Figure`, written by ``fig.savefig`` (Agg for PNG)
    whatever the backend, and freed with its last reference; matplotlib's backend is left as
    the user set it."""
    fig = Figure(**fig_kw)
    return fig, fig.subplots(nrows, ncols)


def _default_robot_size() -> tuple[float, float]:
    robot = RobotParams()
    return robot.body_length, robot.body_width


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
               title: str = "", robot_size: tuple[float, float] | None = None,
               extra: Sequence[tuple[str, Any]] = ()) -> None:
    """Robot (blue), object (red) and object reference (yellow) paths in the plane [m].

    ``robot_size``: body (length, width) of the outlines (default: :class:`RobotParams`'s)."""
    fig, ax = subplots(figsize=(7, 4.5), dpi=120)
    ax.plot(log["ref_obj_x"], log["ref_obj_y"], color=REF_C, lw=2.5, label="reference (object)")
    ax.plot(log["robot_x"], log["robot_y"], color=ROBOT_C, lw=1.2, label="robot")
    ax.plot(log["obj_x"], log["obj_y"], color=OBJECT_C, lw=1.2, label="object")
    for label, xy in extra:
        ax.plot(xy[:, 0], xy[:, 1], ls="--", lw=0.8, label=label)
    _outlines(ax, log, size, *(robot_size or _default_robot_size()))
    ax.set_aspect("equal", adjustable="datalim")
    _finish(fig, ax, path, "x [m]", "y [m]", title)


def _finish(fig: Any, ax: Any, path: str | Path, xlabel: str, ylabel: str, title: str) -> None:
    """Labels, grid, legend and title; save and close."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, lw=0.3)
    ax.legend(loc="best", fontsize=8)
    if title:
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path)


def plot_lateral(runs: Sequence[tuple[str, dict[str, Any]]], path: str | Path,
                 title: str = "") -> None:
    """The object's y position in Σ_r over time for several runs (paper's Fig. "ypos")."""
    fig, ax = subplots(figsize=(7, 3.2), dpi=120)
    for label, log in runs:
        ax.plot(log["t"], log["rel_y"], lw=1.2, label=label)
    _finish(fig, ax, path, "t [s]", "object y in Σ_r [m]", title)


def _draw_room(ax: Any, workspace: Any) -> list[Any]:
    """Walls (black) and obstacles (grey, their clearance dashed); legend handles."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Rectangle

    handles: list[Any] = []
    if workspace is None:
        return handles
    if workspace.bounds is not None:
        x0, y0, x1, y1 = workspace.bounds
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ec="black", lw=1.6,
                               zorder=2))
        c = workspace.clearance
        if c > 0:
            ax.add_patch(Rectangle((x0 + c, y0 + c), x1 - x0 - 2 * c, y1 - y0 - 2 * c,
                                   fill=False, ec="black", lw=0.5, ls=":", zorder=2))
        handles.append(Line2D([], [], color="black", lw=1.6, label="room (clearance dotted)"))
    for poly in workspace.obstacles:
        ax.add_patch(Polygon(np.asarray(poly), closed=True, fc="0.6", ec="0.25", lw=1.0,
                             zorder=2))
    if workspace.obstacles:
        handles.append(Polygon(np.zeros((3, 2)), fc="0.6", ec="0.25", label="obstacle"))
    return handles


def _draw_plan(ax: Any, plan: Any) -> list[Any]:
    """The planned object-centre (dashed) and robot-axle (dotted) path of each push."""
    from matplotlib.lines import Line2D

    from pushmpc.planning.dubins import path_poses
    from pushmpc.planning.sweeps import push_robot_pieces

    cmap = matplotlib.colormaps["tab10"]
    for k, p in enumerate(plan.pushes):
        q = path_poses(p.robot_start(), push_robot_pieces(p), 0.02)
        ox, oy = q[:, 0] + p.d * np.cos(q[:, 2]), q[:, 1] + p.d * np.sin(q[:, 2])
        col = cmap(k % 10)
        ax.plot(ox, oy, color=col, ls="--", lw=1.0, alpha=0.9, zorder=1.5)
        ax.plot(q[:, 0], q[:, 1], color=col, ls=":", lw=0.9, alpha=0.9, zorder=1.5)
        ax.annotate(f"P{k + 1} {p.face}", (ox[len(ox) // 2], oy[len(oy) // 2]), fontsize=7,
                    color=col, textcoords="offset points", xytext=(4, -10))
    return [Line2D([], [], color="0.3", ls="--", lw=1.0, label="planned object path (per push)"),
            Line2D([], [], color="0.3", ls=":", lw=0.9, label="planned robot path (per push)")]


def plot_manipulation(log: dict[str, Any], path: str | Path, size: tuple[float, float],
                      goal: ArrayLike, *, start: ArrayLike | None = None,
                      robot_size: tuple[float, float] | None = None,
                      title: str = "", workspace: Any = None, plan: Any = None) -> None:
    """The complete manipulation task in the plane [m] (paper's Fig. "manip").

    ``log`` is the log of a goal task (:func:`pushmpc.simulate`; it needs the ``phase``
    column). Pushes are drawn solid (robot blue, object red, object reference
    yellow), the repositioning manoeuvres dashed (back grey, around purple, approach green).
    Outlines: the object at the start (black), at every push start (red) and at the end (red,
    filled), the goal (green, dashed, with a star and a heading arrow), the robot at every push
    start (blue). ``workspace`` (a :class:`~pushmpc.planning.Workspace`) draws the room and its
    obstacles, ``plan`` (a :class:`~pushmpc.planning.TaskPlan`) the planned object and robot
    paths of each push, numbered.
    """
    import itertools

    from matplotlib.lines import Line2D

    robot_size = robot_size or _default_robot_size()
    phase = np.asarray(log["phase"]).astype(str)
    kinds = np.char.rstrip(phase, "0123456789")
    n = len(phase)
    bounds = [0, *[i for i in range(1, n) if phase[i] != phase[i - 1]], n]
    styles = {"back": ("tab:gray", ":"), "around": ("tab:purple", "--"),
              "approach": ("tab:green", "-.")}
    fig, ax = subplots(figsize=(8, 5.5), dpi=120)
    push_starts: list[int] = []
    for a, b in itertools.pairwise(bounds):
        kind = str(kinds[a])
        sl = slice(a, min(b + 1, n))  # join each phase to the next one's first point
        if kind == "push":
            push_starts.append(a)
            ax.plot(log["ref_obj_x"][a:b], log["ref_obj_y"][a:b], color=REF_C, lw=2.5,
                    alpha=0.8, zorder=1)
            ax.plot(log["robot_x"][sl], log["robot_y"][sl], color=ROBOT_C, lw=1.3, zorder=3)
            ax.plot(log["obj_x"][sl], log["obj_y"][sl], color=OBJECT_C, lw=1.3, zorder=4)
        else:
            c, ls = styles.get(kind, ("black", "--"))
            ax.plot(log["robot_x"][sl], log["robot_y"][sl], color=c, ls=ls, lw=1.1, zorder=3)

    def obj_outline(pose: ArrayLike, **kw: Any) -> None:
        ax.add_patch(Polygon(box_corners(pose, *size), closed=True, **kw))

    first = (log["obj_x"][0], log["obj_y"][0], log["obj_theta"][0])
    obj_outline(start if start is not None else first, fill=False, ec="black", lw=1.2, zorder=5)
    for k, i in enumerate(push_starts):
        op = (log["obj_x"][i], log["obj_y"][i], log["obj_theta"][i])
        rp = (log["robot_x"][i], log["robot_y"][i], log["robot_theta"][i])
        if k > 0:
            obj_outline(op, fill=False, ec=OBJECT_C, lw=0.8, zorder=5)
        ax.add_patch(Polygon(box_corners(rp, *robot_size), closed=True, fill=False, ec=ROBOT_C,
                             lw=0.8, alpha=0.7, zorder=5))
        ax.annotate(f"push {k + 1}", (op[0], op[1]), textcoords="offset points", xytext=(6, 6),
                    fontsize=8, color=OBJECT_C)
    end = (log["obj_x"][-1], log["obj_y"][-1], log["obj_theta"][-1])
    obj_outline(end, fill=True, fc=OBJECT_C, ec=OBJECT_C, alpha=0.3, lw=1.0, zorder=6)
    g = [float(v) for v in np.asarray(goal, dtype=float).ravel()]
    obj_outline(g, fill=False, ec="tab:green", ls="--", lw=1.4, zorder=7)
    ax.plot(g[0], g[1], marker="*", ms=12, color="tab:green", zorder=8)
    arrow = 0.6 * max(size)
    ax.annotate("", (g[0] + arrow * np.cos(g[2]), g[1] + arrow * np.sin(g[2])), (g[0], g[1]),
                arrowprops={"arrowstyle": "->", "color": "tab:green", "lw": 1.4}, zorder=8)
    handles = [
        Line2D([], [], color=REF_C, lw=2.5, label="object reference (pushes)"),
        Line2D([], [], color=OBJECT_C, lw=1.3, label="object"),
        Line2D([], [], color=ROBOT_C, lw=1.3, label="robot, pushing"),
        *[Line2D([], [], color=c, ls=ls, lw=1.1, label=f"robot, {k}")
          for k, (c, ls) in styles.items()],
        Line2D([], [], color="tab:green", marker="*", ls="--", lw=1.4, label="goal"),
    ]
    handles += _draw_room(ax, workspace)
    if plan is not None:
        handles += _draw_plan(ax, plan)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, lw=0.3)
    ax.legend(handles=handles, loc="best", fontsize=7)
    if title:
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path)


def _wall_segments(bounds: tuple[float, float, float, float]) -> dict[str, Any]:
    """The four sides of the room, keyed by their blocker names (``"wall x = 4.0"``)."""
    from pushmpc.planning.diagnose import wall_name

    x0, y0, x1, y1 = bounds
    return {wall_name("x", x0): ((x0, x0), (y0, y1)), wall_name("x", x1): ((x1, x1), (y0, y1)),
            wall_name("y", y0): ((x0, x1), (y0, y0)), wall_name("y", y1): ((x0, x1), (y1, y1))}


def plot_no_plan(path: str | Path, workspace: Any, size: tuple[float, float],
                 robot: RobotParams, start: ArrayLike, goal: ArrayLike, *,
                 tried: ArrayLike | None = None, blockers: Sequence[str] = (),
                 title: str = "") -> None:
    """Why a goal task has no plan, in the plane [m] (``paths.png`` of a no-plan run).

    The room (walls, obstacles labelled with their index in ``workspace.obstacles``), the
    package's footprint at the start (black) and the goal (green, dashed, heading arrow), the
    robot's footprint (body and bumper) touching each face of both (green where it fits inside
    the room and ``clearance`` from the obstacles, red where not), the object poses the search
    reached (``tried``, (n, 3): small faint arrows) and the walls and obstacles named in
    ``blockers`` (``"workspace.obstacles[2]"``, ``"wall x = 4.0"``: drawn red and thick).
    """
    from matplotlib.lines import Line2D

    from pushmpc.planning.faces import face_kinematics
    from pushmpc.planning.footprint import robot_footprint
    from pushmpc.planning.sweeps import rect_corners

    fig, ax = subplots(figsize=(8, 5.5), dpi=120)
    handles = _draw_room(ax, workspace)
    named = set(blockers)
    for i, poly in enumerate(workspace.obstacles):
        pts = np.asarray(poly)
        hot = f"workspace.obstacles[{i}]" in named
        if hot:
            ax.add_patch(Polygon(pts, closed=True, fc="tab:red", ec="darkred", lw=2.2,
                                 alpha=0.55, zorder=2.5))
        cx, cy = pts.mean(axis=0)
        ax.annotate(f"[{i}]", (cx, cy), ha="center", va="center", fontsize=8,
                    color="darkred" if hot else "black", weight="bold", zorder=9)
    if workspace.bounds is not None:
        for name, (xs, ys) in _wall_segments(workspace.bounds).items():
            if name in named:
                ax.plot(xs, ys, color="tab:red", lw=4.0, solid_capstyle="butt", zorder=2.6)
    if named:
        handles.append(Line2D([], [], color="tab:red", lw=4.0, label="blocking"))
    s = np.asarray(start, dtype=float).reshape(3)
    g = np.asarray(goal, dtype=float).reshape(3)
    t = np.zeros((0, 3)) if tried is None else np.asarray(tried, dtype=float).reshape(-1, 3)
    if len(t):
        t = t[np.all(np.isfinite(t), axis=1)]
        step = max(1, len(t) // 2000)
        t = t[::step]
        arrow = 0.25 * min(size)
        ax.quiver(t[:, 0], t[:, 1], arrow * np.cos(t[:, 2]), arrow * np.sin(t[:, 2]),
                  angles="xy", scale_units="xy", scale=1.0, color="tab:purple", alpha=0.25,
                  width=0.002, zorder=1.2)
        ax.plot(t[:, 0], t[:, 1], ".", ms=2, color="tab:purple", alpha=0.3, zorder=1.2)
        handles.append(Line2D([], [], color="tab:purple", marker=".", ls="", alpha=0.5,
                              label=f"poses the search reached ({len(t)})"))
    kin = face_kinematics(size, robot.bumper_offset, 1.0, 1.0)
    fp = robot_footprint(robot)
    for pose in (s, g):
        for f in kin.values():
            corners = rect_corners(f.robot_poses(pose)[None], fp)
            fits = bool(workspace.poses_clear(corners)[0])
            col = "tab:green" if fits else "tab:red"
            ax.add_patch(Polygon(corners[0], closed=True, fill=True, fc=col, alpha=0.12,
                                 ec=col, lw=0.9, zorder=4))
    ax.add_patch(Polygon(box_corners(s, *size), closed=True, fill=False, ec="black", lw=1.4,
                         zorder=6))
    ax.add_patch(Polygon(box_corners(g, *size), closed=True, fill=False, ec="tab:green", ls="--",
                         lw=1.4, zorder=6))
    arrow = 0.6 * max(size)
    for pose, col in ((s, "black"), (g, "tab:green")):
        ax.annotate("", (pose[0] + arrow * np.cos(pose[2]), pose[1] + arrow * np.sin(pose[2])),
                    (pose[0], pose[1]), arrowprops={"arrowstyle": "->", "color": col, "lw": 1.2},
                    zorder=7)
    ax.plot(g[0], g[1], marker="*", ms=12, color="tab:green", zorder=8)
    handles += [
        Line2D([], [], color="black", lw=1.4, label="package at the start"),
        Line2D([], [], color="tab:green", ls="--", marker="*", lw=1.4, label="package at the goal"),
        Polygon(np.zeros((3, 2)), fc="tab:green", alpha=0.3, ec="tab:green",
                label="robot at a face: fits"),
        Polygon(np.zeros((3, 2)), fc="tab:red", alpha=0.3, ec="tab:red",
                label="robot at a face: blocked"),
    ]
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, lw=0.3)
    ax.legend(handles=handles, loc="best", fontsize=7)
    if title:
        ax.set_title(title, fontsize=9, wrap=True)
    fig.tight_layout()
    fig.savefig(path)
