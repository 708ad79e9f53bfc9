"""The report's figures, drawn from the parts' data (matplotlib on the Agg backend, the ``report`` extra)."""

from __future__ import annotations

import numpy as np

from ..sim import PAPER_SCENARIOS
from .configs import PAPER


def pyplot():
    """``matplotlib.pyplot`` on the non-interactive Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, path, layout: bool = True) -> str:
    """Save ``fig`` as a PNG at ``path`` and close it; returns the file name."""
    if layout:
        fig.tight_layout()
    fig.savefig(path, dpi=110, bbox_inches="tight")
    pyplot().close(fig)
    return str(path.name if hasattr(path, "name") else path)


def fig7(part, outdir) -> str:
    """Draw this part's figure into ``outdir``; returns the file name."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8))
    labels = list(part["results"])
    scen = list(PAPER_SCENARIOS)
    width = 0.8 / len(labels)
    for ax, key in zip(axes, ("progress", "impulse")):
        for j, lab in enumerate(labels):
            mean = [part["results"][lab][s][key]["mean"] for s in scen]
            std = [part["results"][lab][s][key]["std"] for s in scen]
            ax.bar(
                np.arange(3) + (j - len(labels) / 2 + 0.5) * width,
                mean,
                width,
                yerr=std,
                capsize=2,
                label=lab,
            )
        ax.set_xticks(np.arange(3), scen)
        ax.set_title(f"{key} (mean and std of {part['runs']} runs, noise 0.05)", fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylim(0.5, 1.05)
    handles, labs = axes[0].get_legend_handles_labels()
    fig.legend(handles, labs, loc="lower center", ncol=min(4, len(labs)), fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    return save(fig, outdir / "fig7.png", layout=False)


def fig8(part, outdir) -> str:
    """Draw this part's figure into ``outdir``; returns the file name."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for method, colour in (("fcca", "tab:blue"), ("dcca", "tab:orange")):
        d = part[method]
        x = np.array(d["resolutions"], float)
        ax.plot(x, d["seconds"], "o", color=colour, label=f"{method.upper()} grid")
        xs = np.linspace(x.min(), x.max(), 200)
        f = d["fit"]
        ax.plot(
            xs,
            f["a"] * xs ** f["b"] + f["c"],
            "--",
            color=colour,
            label=f"fit a x^b + c, b = {f['b']:.2f} (paper {PAPER['fig8_b_' + method]})",
        )
    for k, (label, t) in enumerate(part["backends"].items()):
        ax.axhline(t, color=f"C{k + 2}", lw=1, label=f"{label}: {t * 1e3:.1f} ms")
    ax.set_yscale("log")
    ax.set_xlabel("search resolution a")
    ax.set_ylabel("time of one 20-s simulation [s]")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    return save(fig, outdir / "fig8.png")


def fig9(part, outdir) -> str:
    """Draw this part's figure into ``outdir``; returns the file name."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    res = part["resolutions"]
    for ax, key in zip(axes, ("progress", "impulse")):
        for k, sc in enumerate(PAPER_SCENARIOS):
            mean = [e[key]["mean"] for e in part["grid"][sc]]
            std = [e[key]["std"] for e in part["grid"][sc]]
            ax.errorbar(res, mean, yerr=std, fmt="o-", capsize=2, color=f"C{k}", label=f"{sc}, FCCA grid")
            ax.axhline(
                part["exact"][sc][key]["mean"], color=f"C{k}", ls="--", lw=1, label=f"{sc}, exact (fcca/clarabel)"
            )
        ax.set_xscale("log", base=2)
        ax.set_xlabel("search resolution a")
        ax.set_title(f"FCCA {key} against the resolution ({part['runs']} runs each)", fontsize=9)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    return save(fig, outdir / "fig9.png")


def pareto(part, outdir) -> str:
    """Draw this part's figure into ``outdir``; returns the file name."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(10.5, 5.6))
    items = sorted(part["results"].items(), key=lambda kv: kv[1]["median_time"])
    for k, (label, r) in enumerate(items):
        g = max(r["median_gap"], 1e-12)
        ax.scatter(r["median_time"] * 1e3, g, color=f"C{k % 10}", marker="osD^v"[k // 10 % 5], s=36,
                   label=f"{k + 1}: {label}", zorder=3)  # fmt: skip
        ax.annotate(str(k + 1), (r["median_time"] * 1e3, g), fontsize=7, xytext=(4, 3), textcoords="offset points")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("median decision time [ms]")
    ax.set_ylabel("median gap to the exact FCCA optimum (floored at 1e-12)")
    ax.set_title(f"Accuracy against time, {part['encounters']} encounters", fontsize=9)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, frameon=False)
    return save(fig, outdir / "pareto.png")


def closed_loop(part, outdir) -> str:
    """Draw this part's figure into ``outdir``; returns the file name."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), sharey=True)
    methods = list(part["results"])
    variants = list(part["variants"])
    width = 0.8 / len(variants)
    for ax, sc in zip(axes, PAPER_SCENARIOS):
        for j, vl in enumerate(variants):
            rates = [
                part["results"][m].get(vl, {}).get(sc, {}).get("collision_rate", np.nan) for m in methods
            ]
            ax.bar(np.arange(len(methods)) + (j - len(variants) / 2 + 0.5) * width, rates, width, label=vl)
        ax.set_xticks(np.arange(len(methods)), methods, rotation=40, ha="right", fontsize=7)
        ax.set_title(f"{sc}: collision rate ({part['seeds']} seeds, noise 0.05)", fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("fraction of runs with contact")
    axes[0].legend(fontsize=7)
    return save(fig, outdir / "closed_loop.png")

