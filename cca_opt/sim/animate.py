"""Pictures and animations of fleet runs (matplotlib, the ``report`` extra; GIFs with Pillow)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _extent(result, pad_factor: float = 1.3):
    pos = result.trajectory.positions.reshape(-1, 2)
    pts = [pos]
    f = result.scenario.fleet
    if f.goals is not None:
        pts.append(f.goals[f.has_goal])
    for o in result.scenario.obstacles:
        pts.append(o.vertices if o.kind == "polygon" else o.centre[None] + np.array([[1, 1], [-1, -1]]) * o.radius)
    allp = np.concatenate(pts)
    pad = float(np.max(f.radius)) * pad_factor
    return allp.min(axis=0) - pad, allp.max(axis=0) + pad


def _draw_obstacles(ax, obstacles):
    from matplotlib.patches import Circle, Polygon

    for o in obstacles:
        if o.kind == "disc":
            ax.add_patch(Circle(o.centre, o.radius, color="0.35", alpha=0.8))
        else:
            ax.add_patch(Polygon(o.vertices, closed=True, color="0.35", alpha=0.8))


def _title(result) -> str:
    m, cfg = result.metrics, result.config
    span = "-" if not np.isfinite(m["makespan_ratio"]) else f"{m['makespan_ratio']:.2f}x"
    return (f"{result.scenario.name}: {cfg['method']}/{cfg['backend']}, noise {cfg['noise']:g}, seed {cfg['seed']}\n"
            f"arrived {m['arrived']}/{m['robots']}, makespan {span} ideal, contacts {m['collisions']}, "
            f"max penetration {m['max_penetration'] * 100:.1f} %")  # fmt: skip


def plot_fleet(result, path=None, ax=None):
    """The whole run: every robot's path, its start and goal, the obstacles, the contacts.

    Saved to ``path`` if given.
    """
    plt = _pyplot()
    from matplotlib.patches import Circle

    tr, sc = result.trajectory, result.scenario
    lo, hi = _extent(result)
    own = ax is None
    if own:
        w = 6.5
        h = float(np.clip(w * (hi[1] - lo[1]) / (hi[0] - lo[0]), 3.0, 9.0))
        fig, ax = plt.subplots(figsize=(w, h + 0.6))
    _draw_obstacles(ax, sc.obstacles)
    n = tr.positions.shape[1]
    colours = plt.get_cmap("hsv")(np.linspace(0, 1, n, endpoint=False))
    for i in range(n):
        p = tr.positions[:, i]
        ax.plot(p[:, 0], p[:, 1], "-", color=colours[i], lw=0.8, alpha=0.8)
        ax.add_patch(Circle(p[-1], sc.fleet.radius[i], fill=False, color=colours[i], lw=0.8))
        if sc.fleet.has_goal[i]:
            ax.plot(*sc.fleet.goals[i], "x", color=colours[i], ms=4)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_title(_title(result), fontsize=8)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    if own and path is not None:
        fig.savefig(path, dpi=110, bbox_inches="tight")
        plt.close(fig)
        return Path(path)
    return ax


def animate_fleet(result, path, fps: int = 20, max_frames: int = 300, trail: int = 20) -> Path:
    """A GIF of the run: robots as discs, their goals, short trails and a clock (Pillow writer)."""
    plt = _pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle

    tr, sc = result.trajectory, result.scenario
    lo, hi = _extent(result)
    n = tr.positions.shape[1]
    frames = np.unique(np.linspace(0, len(tr.t) - 1, min(max_frames, len(tr.t))).round().astype(int))
    w = 5.5
    h = float(np.clip(w * (hi[1] - lo[1]) / (hi[0] - lo[0]), 3.0, 8.0))
    fig, ax = plt.subplots(figsize=(w, h + 0.5))
    _draw_obstacles(ax, sc.obstacles)
    colours = plt.get_cmap("hsv")(np.linspace(0, 1, n, endpoint=False))
    if sc.fleet.goals is not None:
        g = sc.fleet.has_goal
        ax.scatter(sc.fleet.goals[g, 0], sc.fleet.goals[g, 1], marker="x", s=12, c=colours[g], lw=0.8)
    discs = PatchCollection([Circle(tr.positions[0, i], sc.fleet.radius[i]) for i in range(n)], facecolor=colours,
                            edgecolor="k", linewidth=0.3, alpha=0.85)  # fmt: skip
    ax.add_collection(discs)
    trails = [ax.plot([], [], "-", color=colours[i], lw=0.7, alpha=0.6)[0] for i in range(n)]
    clock = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=8)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_title(_title(result), fontsize=7)
    ax.set_xticks([])
    ax.set_yticks([])

    def update(k):
        discs.set_paths([Circle(tr.positions[k, i], sc.fleet.radius[i]) for i in range(n)])
        step = max(1, len(tr.t) // max_frames)
        for i in range(n):
            seg = tr.positions[max(0, k - trail * step) : k + 1 : step, i]
            trails[i].set_data(seg[:, 0], seg[:, 1])
        clock.set_text(f"t = {tr.t[k]:.1f} s   arrived {int(tr.arrived[k].sum())}/{n}")
        return [discs, clock, *trails]

    anim = FuncAnimation(fig, update, frames=frames, blit=False)
    anim.save(str(path), writer=PillowWriter(fps=fps), dpi=80)
    plt.close(fig)
    return Path(path)
