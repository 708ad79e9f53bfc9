"""``cca-opt report``: the project's main job.

Writes ``DIR/report.md`` (tables and figures, with the command and versions that
produced them) and ``DIR/results.json`` (every raw number).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from .._jsonio import jsonable
from . import accuracy, agreement, closed_loop, paper_figures, plots, render
from .configs import FULL, PRESETS, QUICK, TINY  # noqa: F401 - the presets, re-exported
from .executor import Executor
from .provenance import provenance, versions  # noqa: F401 - versions, re-exported
from .render import RESULT_KEYS  # noqa: F401


def example(outdir: Path) -> dict:
    """One simulated encounter's trajectory plot (the README's picture)."""
    from ..sim import simulate
    from ..sim.plot import plot_run

    res = simulate("face_to_face", "fcca", "clarabel", seed=1)
    plot_run(res, outdir / "trajectory.png")
    return {
        "scenario": "face_to_face",
        "method": "fcca",
        "backend": "clarabel",
        "seed": 1,
        "metrics": res.metrics,
        "figure": "trajectory.png",
    }


def build(
    outdir,
    preset: str = "quick",
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    command: str | None = None,
    config: dict | None = None,
) -> dict:
    """Run every part, then write ``report.md``, ``results.json`` and the figures to ``outdir``."""
    cfg = dict(config or PRESETS[preset])
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    elapsed = {}
    results = {}
    with Executor(workers=workers, scheduler=scheduler, progress=progress) as ex:

        def part(name, fn):
            start = time.perf_counter()
            results[name] = fn()
            elapsed[name] = time.perf_counter() - start
            if progress:
                print(f"  {name}: {elapsed[name]:.1f} s", file=sys.stderr)

        part("agreement", lambda: agreement.run(cfg, ex))
        part("fig7", lambda: paper_figures.fig7(cfg, ex))
        part("fig8", lambda: paper_figures.fig8(cfg, progress))
        part("fig9", lambda: paper_figures.fig9(cfg, ex))
        part("accuracy_time", lambda: accuracy.run(cfg, progress))
        part("closed_loop", lambda: closed_loop.run(cfg, ex))
        if cfg.get("fleets"):
            from . import fleets

            part("fleets", lambda: fleets.run(cfg, ex, progress))
        if cfg.get("perception"):
            from . import perception

            part("perception", lambda: perception.run(cfg["perception"], ex, progress))
        part("example", lambda: example(outdir))
        where = ex.describe()
    figures = {
        "fig7": plots.fig7(results["fig7"], outdir),
        "fig8": plots.fig8(results["fig8"], outdir),
        "fig9": plots.fig9(results["fig9"], outdir),
        "pareto": plots.pareto(results["accuracy_time"], outdir),
        "closed_loop": plots.closed_loop(results["closed_loop"], outdir),
        "trajectory": results["example"]["figure"],
    }
    if "fleets" in results:
        from . import fleets

        figures.update(fleets.plot(results["fleets"], outdir))
    if "perception" in results:
        from . import perception

        figures.update(perception.plot(results["perception"], outdir))
    meta = {**provenance(command or "cca_opt.studies.report.build"), "preset": preset, "config": cfg,
            "executor": where, "elapsed_seconds": elapsed, "figures": figures}
    results = {"meta": meta, **results}
    (outdir / "results.json").write_text(json.dumps(results, indent=1, default=jsonable))
    (outdir / "report.md").write_text(render.report(results))
    return results


#: The parts that ``cca-opt validate`` runs one at a time.
PARTS = ("agreement", "figures", "accuracy", "closed-loop")


def run_part(name: str, outdir, preset: str = "quick", workers=None, scheduler=None, progress=True) -> str:
    """Run one part of the report, write ``DIR/<part>.json`` and its figures; return its markdown."""
    cfg = PRESETS[preset]
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    with Executor(workers=workers, scheduler=scheduler, progress=progress) as ex:
        if name == "agreement":
            data = agreement.run(cfg, ex)
            text = render.agreement(data)
        elif name == "figures":
            data = {
                "fig7": paper_figures.fig7(cfg, ex),
                "fig8": paper_figures.fig8(cfg, progress),
                "fig9": paper_figures.fig9(cfg, ex),
            }
            plots.fig7(data["fig7"], outdir)
            plots.fig8(data["fig8"], outdir)
            plots.fig9(data["fig9"], outdir)
            text = render.figures(data["fig7"], data["fig8"], data["fig9"])
        elif name == "accuracy":
            data = accuracy.run(cfg, progress)
            plots.pareto(data, outdir)
            text = render.accuracy(data)
        else:
            data = closed_loop.run(cfg, ex)
            plots.closed_loop(data, outdir)
            text = render.closed_loop(data)
    (outdir / f"{name}.json").write_text(json.dumps(data, indent=1, default=jsonable))
    (outdir / f"{name}.md").write_text(text + "\n")
    return text
