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
    m = result.metrics
    span = "-" if not np.isfinite(m["makespan_ratio"]) else f"{m['makespan_ratio']:.2f}x"
    return (f"{_name(result)}\n"
            f"arrived {m['arrived']}/{m['robots']}, makespan {span} ideal, contacts {m['collisions']}, "
            f"max penetration {m['max_penetration'] * 100:.1f} %")  # fmt: skip


def _name(result) -> str:
    cfg = result.config
    uni = ", unicycles (black: heading)" if result.trajectory.headings is not None else ""
    return f"{result.scenario.name}: {cfg['method']}/{cfg['backend']}{uni}, noise {cfg['noise']:g}, seed {cfg['seed']}"


def _colours(plt, n):
    """One colour per robot, following its place on the start (cyclic, so that neighbours on a circle differ)."""
    return plt.get_cmap("twilight_shifted" if n > 12 else "tab10")(
        np.linspace(0, 1, n, endpoint=False) if n > 12 else np.arange(n) % 10)


def plot_fleet(result, path=None, ax=None):
    """The whole run: every robot's path from its start (o) to its end (its disc), its goal (x), the obstacles.

    Saved to ``path`` if given.
    """
    plt = _pyplot()
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle

    tr, sc = result.trajectory, result.scenario
    lo, hi = _extent(result)
    own = ax is None
    if own:
        w = 6.5
        h = float(np.clip(w * (hi[1] - lo[1]) / (hi[0] - lo[0]), 3.0, 9.0))
        fig, ax = plt.subplots(figsize=(w, h + 0.9))
    _draw_obstacles(ax, sc.obstacles)
    n = tr.positions.shape[1]
    colours = _colours(plt, n)
    for i in range(n):
        p = tr.positions[:, i]
        ax.plot(p[:, 0], p[:, 1], "-", color=colours[i], lw=0.8, alpha=0.8)
        ax.plot(*p[0], "o", color=colours[i], ms=3)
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
    marks = [Line2D([], [], marker="o", ls="", color="0.3", ms=3, label="start"),
             Line2D([], [], ls="-", color="0.3", lw=0.8, label="path"),
             Line2D([], [], marker="o", ls="", mfc="none", color="0.3", ms=8, label="robot at the end"),
             Line2D([], [], marker="x", ls="", color="0.3", ms=4, label="goal")]  # fmt: skip
    ax.legend(handles=marks, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=4, fontsize=7, frameon=False,
              title="one colour per robot", title_fontsize=7)  # fmt: skip
    if own and path is not None:
        fig.savefig(path, dpi=110, bbox_inches="tight")
        plt.close(fig)
        return Path(path)
    return ax


def animate_fleet(result, path, fps: int = 15, max_frames: int = 180, trail: int = 20) -> Path:
    """A GIF of the run: robots as discs, their goals, short trails (Pillow writer).

    Above the plot: the clock, the robots home and the closest approach so far (centre distance
    over the combined radius).
    """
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
    fig, ax = plt.subplots(figsize=(w, h + 0.4), layout="constrained")
    _draw_obstacles(ax, sc.obstacles)
    colours = _colours(plt, n)
    if sc.fleet.goals is not None:
        g = sc.fleet.has_goal
        ax.scatter(sc.fleet.goals[g, 0], sc.fleet.goals[g, 1], marker="x", s=12, c=colours[g], lw=0.8)
    discs = PatchCollection([Circle(tr.positions[0, i], sc.fleet.radius[i]) for i in range(n)], facecolor=colours,
                            edgecolor="k", linewidth=0.3, alpha=0.85)  # fmt: skip
    ax.add_collection(discs)
    trails = [ax.plot([], [], "-", color=colours[i], lw=0.7, alpha=0.6)[0] for i in range(n)]
    heads = tr.headings
    noses = [ax.plot([], [], "-", color="k", lw=0.9)[0] for _ in range(n)] if heads is not None else []
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]", fontsize=7)
    ax.set_ylabel("y [m]", fontsize=7)
    ax.tick_params(labelsize=6)
    ax.grid(alpha=0.25)
    closest = _closest_so_far(tr.positions, sc.fleet.radius)
    title = ax.set_title("", fontsize=7)

    def update(k):
        discs.set_paths([Circle(tr.positions[k, i], sc.fleet.radius[i]) for i in range(n)])
        step = max(1, len(tr.t) // max_frames)
        for i in range(n):
            seg = tr.positions[max(0, k - trail * step) : k + 1 : step, i]
            trails[i].set_data(seg[:, 0], seg[:, 1])
        for i, nose in enumerate(noses):  # a unicycle's heading: a line from its centre to its rim
            c, r = tr.positions[k, i], sc.fleet.radius[i]
            nose.set_data([c[0], c[0] + r * np.cos(heads[k, i])], [c[1], c[1] + r * np.sin(heads[k, i])])
        title.set_text(f"{_name(result)}\nt = {tr.t[k]:.1f} s, home {int(tr.arrived[k].sum())}/{n}, "
                       f"closest so far {closest[k]:.2f} of the combined radius")  # fmt: skip
        return [discs, title, *trails, *noses]

    anim = FuncAnimation(fig, update, frames=frames, blit=False)
    anim.save(str(path), writer=PillowWriter(fps=fps), dpi=80)
    plt.close(fig)
    return Path(path)


def _closest_so_far(positions, radius) -> np.ndarray:
    """Per step: the least centre distance over the combined radius of any pair, up to that step (at the steps)."""
    from scipy.spatial import cKDTree

    out = np.full(len(positions), np.inf)
    if positions.shape[1] < 2:
        return out
    for k, p in enumerate(positions):
        d, j = cKDTree(p).query(p, k=2)
        out[k] = float(np.min(d[:, 1] / (radius + radius[j[:, 1]])))
    return np.minimum.accumulate(out)
