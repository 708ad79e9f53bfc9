"""Trajectory plot of one run (matplotlib, the ``report`` extra)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..pair.geometry import min_distance

SIDE_COLOURS = {"left": "tab:purple", "right": "tab:green"}


def plot_run(result, path=None, every: int = 4, ax=None):
    """Draw both trajectories of a run.

    The robots' discs every ``every`` steps, the closest approach (continuous in
    time) and the side each robot chose at each step. Saved to ``path`` if given, and
    then the path is returned; otherwise the axes.
    """
    import matplotlib

    if path is not None:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    tr, sc = result.trajectory, result.scenario
    own = ax is None
    pad = float(np.max(sc.radius)) * 1.2
    lo, hi = tr.positions.reshape(-1, 2).min(axis=0) - pad, tr.positions.reshape(-1, 2).max(axis=0) + pad
    if own:  # a figure of the data's own aspect ratio, the legend beside it
        width = 7.5
        height = float(np.clip(width * 0.78 * (hi[1] - lo[1]) / (hi[0] - lo[0]), 2.2, 7.0)) + 1.2
        fig, ax = plt.subplots(figsize=(width, height))
    colours, markers = ("tab:blue", "tab:orange"), ("o", "^")
    paths, choices = [], []
    for i, name in enumerate("AB"):
        p = tr.positions[:, i]
        paths += ax.plot(p[:, 0], p[:, 1], "-", color=colours[i], lw=1.2, label=f"robot {name} (a disc every "
                         f"{every} steps)")  # fmt: skip
        for k in range(0, len(p), every):
            ax.add_patch(Circle(p[k], sc.radius[i], fill=False, color=colours[i], alpha=0.35, lw=0.8))
        for side in ("right", "left"):  # where robot i predicted a collision, the side it chose
            ks = np.flatnonzero(tr.sides[:, i] == side)
            if ks.size:
                choices.append(ax.scatter(p[ks, 0], p[ks, 1], s=16, color=SIDE_COLOURS[side], marker=markers[i],
                                          zorder=3, label=f"{name} chose {side}"))  # fmt: skip
    # closest approach, continuous in time
    vel = tr.velocities[1:]
    pos = tr.positions[:-1]
    sep = min_distance(pos[:, 0], pos[:, 1], vel[:, 0], vel[:, 1], sc.dt)
    k = int(np.argmin(sep))
    w = vel[k, 1] - vel[k, 0]
    rel = pos[k, 1] - pos[k, 0]
    t = 0.0 if not (w @ w) else float(np.clip(-(rel @ w) / (w @ w), 0.0, sc.dt))
    a, b = pos[k, 0] + vel[k, 0] * t, pos[k, 1] + vel[k, 1] * t
    for i, c in enumerate((a, b)):
        ax.add_patch(Circle(c, sc.radius[i], fill=True, color=colours[i], alpha=0.25))
    closest = ax.plot([a[0], b[0]], [a[1], b[1]], "k--", lw=1.0,
                      label=f"closest {sep[k]:.3f} m at t={k * sc.dt + t:.2f} s")  # fmt: skip
    m, cfg = result.metrics, result.config
    ax.set_title(
        f"{sc.name}: {cfg['method']}/{cfg['backend']}, noise {cfg['noise']:g}, seed {cfg['seed']}\n"
        f"progress {m['progress']:.3f}, impulse {m['impulse']:.3f}, "
        f"collided {m['collided']}",
        fontsize=9,
    )
    ax.set_aspect("equal")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(handles=[*paths, *choices, *closest], fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0),
              borderaxespad=0.0)  # fmt: skip
    ax.grid(alpha=0.3)
    if own and path is not None:
        fig.tight_layout()
        fig.savefig(path, dpi=120, bbox_inches="tight")
        plt.close(fig)
        return Path(path)
    return ax
