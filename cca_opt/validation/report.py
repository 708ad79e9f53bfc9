"""``cca-opt report``: the project's main job.

Writes ``DIR/report.md`` (tables and figures, with the command and versions that
produced them) and ``DIR/results.json`` (every raw number).
"""

from __future__ import annotations

import datetime
import importlib.metadata
import json
import platform
import sys
import time
from pathlib import Path

from .._jsonio import jsonable
from . import accuracy, agreement, closed_loop, paper_figures
from .executor import Executor

#: The quick report (the README's main job).
QUICK = {
    "n_random": 100,
    "seed": 2004,
    "fig7_runs": 10,
    "fig7_check_runs": 40,
    "fig8_fcca_resolutions": [2, 4, 6, 8, 12, 16, 20, 24, 28, 32],
    "fig8_dcca_resolutions": [2, 4, 8, 16, 32, 64, 128],
    "fig8_repeats": 3,
    "fig9_runs": 10,
    "fig9_resolutions": [2, 3, 4, 5, 6, 8, 12, 16, 24, 32],
    "accuracy_encounters": 100,
    "accuracy_fcca_resolutions": [4, 8, 16, 32, 64],
    "accuracy_large_grid_encounters": 20,
    "accuracy_dcca_resolutions": [16, 64],
    "closed_loop_seeds": 40,
}
#: The full report: 200 seeds per scenario in closed loop, finer sweeps.
FULL = {
    **QUICK,
    "n_random": 400,
    "fig8_fcca_resolutions": [2, 4, 6, 8, 12, 16, 20, 24, 32, 40, 48, 64],
    "fig8_dcca_resolutions": [2, 4, 8, 16, 32, 64, 128, 256],
    "fig8_repeats": 5,
    "fig9_resolutions": [2, 3, 4, 5, 6, 8, 12, 16, 24, 32, 48],
    "accuracy_encounters": 300,
    "accuracy_large_grid_encounters": 60,
    "fig7_check_runs": 200,
    "closed_loop_seeds": 200,
}
#: A tiny configuration for the end-to-end test.
TINY = {
    **QUICK,
    "n_random": 4,
    "fig7_runs": 2,
    "fig7_check_runs": 3,
    "fig8_fcca_resolutions": [2, 3, 4, 6],
    "fig8_dcca_resolutions": [2, 4, 8, 16],
    "fig9_runs": 1,
    "fig9_resolutions": [2, 4],
    "accuracy_encounters": 3,
    "accuracy_fcca_resolutions": [4, 8],
    "accuracy_large_grid_encounters": 2,
    "accuracy_dcca_resolutions": [8],
    "closed_loop_seeds": 2,
}
PRESETS = {"quick": QUICK, "full": FULL, "tiny": TINY}

#: Top-level keys of results.json.
RESULT_KEYS = ("meta", "agreement", "fig7", "fig8", "fig9", "accuracy_time", "closed_loop", "example")

PACKAGES = ("numpy", "scipy", "casadi", "clarabel", "cvxpy", "pyrvo", "dask", "distributed", "matplotlib")


def versions() -> dict:
    """Versions of Python, cca_opt and the packages the report used."""
    out = {"python": sys.version.split()[0], "cca_opt": _version("cca_opt")}
    out.update({p: _version(p) for p in PACKAGES})
    return out


def _version(name):
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return None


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
    """Run every part and write ``report.md``, ``results.json`` and the figures to ``outdir``."""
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
        part("fig8", lambda: paper_figures.fig8(cfg))
        part("fig9", lambda: paper_figures.fig9(cfg, ex))
        part("accuracy_time", lambda: accuracy.run(cfg))
        part("closed_loop", lambda: closed_loop.run(cfg, ex))
        part("example", lambda: example(outdir))
        where = ex.describe()
    figures = {
        "fig7": paper_figures.plot_fig7(results["fig7"], outdir),
        "fig8": paper_figures.plot_fig8(results["fig8"], outdir),
        "fig9": paper_figures.plot_fig9(results["fig9"], outdir),
        "pareto": accuracy.plot(results["accuracy_time"], outdir),
        "closed_loop": closed_loop.plot(results["closed_loop"], outdir),
        "trajectory": results["example"]["figure"],
    }
    meta = {
        "command": command or "cca_opt.validation.report.build",
        "preset": preset,
        "config": cfg,
        "versions": versions(),
        "machine": {
            "platform": platform.platform(),
            "processor": platform.processor(),
            "cpus": __import__("os").cpu_count(),
        },
        "executor": where,
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "elapsed_seconds": elapsed,
        "figures": figures,
    }
    results = {"meta": meta, **results}
    (outdir / "results.json").write_text(json.dumps(results, indent=1, default=jsonable))
    (outdir / "report.md").write_text(markdown(results))
    return results


def _closed_loop_summary(part: dict) -> str:
    """One line: how often the methods make contact under the paper's noise, with and without the margin."""

    def rates(variant, orca):
        return [
            row["collision_rate"]
            for ml, variants in part["results"].items()
            if ml.startswith("ORCA") == orca and variant in variants
            for row in variants[variant].values()
        ]

    cca, cca_m = rates("as in the paper", False), rates("margin 1 sigma", False)
    orca = rates("as in the paper", True)
    text = (
        f"- Closed loop under the paper's noise ({part['seeds']} seeds per scenario): the CCA methods "
        f"make contact in {min(cca) * 100:.0f}-{max(cca) * 100:.0f} % of runs as the paper has them, "
        f"and in at most {max(cca_m) * 100:.0f} % with the radius margin of 1 sigma"
    )
    if orca:
        text += f"; ORCA in {min(orca) * 100:.0f}-{max(orca) * 100:.0f} %"
    return text + "."


def markdown(results: dict) -> str:
    """The whole report."""
    meta = results["meta"]
    vers = ", ".join(f"{k} {v}" for k, v in meta["versions"].items() if v)
    checks = results["agreement"]["checks"]
    passed = sum(c["passed"] for c in checks)
    acc = results["accuracy_time"]["results"]
    front = accuracy.pareto_front(acc)
    ex = results["example"]["metrics"]
    lines = [
        "# cca_opt validation report",
        "",
        f"Produced by `{meta['command']}` ({meta['preset']} preset) on {meta['date']}, "
        f"{meta['executor']}, {meta['machine']['platform']} with {meta['machine']['cpus']} CPUs.",
        "",
        f"Versions: {vers}.",
        "",
        "Every number below is in `results.json` next to this file; rerunning the command reproduces "
        "them (decision and simulation times aside).",
        "",
        "## Summary",
        "",
        f"- Agreement checks: {passed} of {len(checks)} pass.",
        f"- Pareto front of decision time against gap to the exact FCCA optimum: {', '.join(front)}.",
        "- The exact FCCA (`fcca/clarabel`) takes "
        f"{acc['fcca/clarabel']['median_time'] * 1e3:.2f} ms per decision (median); "
        + (
            f"the paper's FCCA grid at resolution 32 takes {acc['fcca/grid-32']['median_time'] * 1e3:.1f} ms "
            f"and misses the optimum by {acc['fcca/grid-32']['median_gap']:.2e} (median). "
            if "fcca/grid-32" in acc
            else ""
        )
        + f"SCCA takes {acc['scca/analytic']['median_time'] * 1e6:.0f} us.",
        _closed_loop_summary(results["closed_loop"]),
        "",
        "## 1. Agreement with the references",
        "",
        agreement.markdown(results["agreement"]),
        "",
        "## 2. The paper's figures",
        "",
        paper_figures.markdown(results["fig7"], results["fig8"], results["fig9"]),
        "",
        "## 3. Accuracy against time",
        "",
        accuracy.markdown(results["accuracy_time"]),
        "",
        "## 4. Closed loop under noise",
        "",
        closed_loop.markdown(results["closed_loop"]),
        "",
        "## Example run",
        "",
        "`cca-opt simulate --scenario face_to_face --method fcca --backend clarabel --seed 1 "
        "--plot trajectory.png`: "
        f"min separation {ex['min_separation']:.3f} m, progress {ex['progress']:.3f}, "
        f"impulse {ex['impulse']:.3f}.",
        "",
        "![Example trajectory](trajectory.png)",
        "",
        "## results.json",
        "",
        "Top-level keys: " + ", ".join(f"`{k}`" for k in RESULT_KEYS) + ". `meta`: command, preset, config, "
        "versions, machine, executor, date, elapsed seconds per part, figure files. `agreement`: per "
        "backend feasibility and FCCA-cost gaps, and the checks. `fig7`/`fig9`: mean and std of progress "
        "and impulse; `fig7.claims`: the paper's statements with our verdicts, standard-deviation "
        "ratios and their bootstrap intervals. `fig8`: seconds per simulation per resolution, the "
        "fits, the backends' lines and the paper's numbers. `accuracy_time`: per configuration "
        "median/p90 time, median/max gap, feasibility. `closed_loop`: per method, option set and "
        "scenario the collision rate and its 95 % interval, inconsistent and unilateral steps, "
        "progress, impulse, separation.",
        "",
    ]
    return "\n".join(lines)


def _check(args) -> None:
    """Everything ``report`` and ``validate`` can check before they start."""
    from ..cli import output_dir, require, scheduler_address

    require("matplotlib", "scipy", "tqdm", "clarabel", "cvxpy", "casadi", what=f"cca-opt {args.command}")
    output_dir(args.out, "--out")
    args.scheduler = scheduler_address(args.scheduler)


def add_parser(sub) -> None:
    """Register ``cca-opt report``."""
    from ..cli import count

    p = sub.add_parser("report", help="run the validation and write DIR/report.md and DIR/results.json")
    p.add_argument("--out", default="report", help="output directory, created if needed (default: report)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--quick", dest="preset", action="store_const", const="quick",
                   help=f"the quick report (default): {QUICK['closed_loop_seeds']} seeds per scenario in closed loop")
    g.add_argument("--full", dest="preset", action="store_const", const="full",
                   help=f"the full report: {FULL['closed_loop_seeds']} seeds per scenario in closed loop, "
                   "finer sweeps")
    p.add_argument("--workers", type=count(1), default=None, help="local worker processes (default: all cores)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="a Dask scheduler (tcp://host:port) to run the sweeps on")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(func=_cmd, check=_check, preset="quick")


def _cmd(args) -> int:
    command = (
        "cca-opt " + " ".join(sys.argv[1:])
        if sys.argv and sys.argv[0].endswith("cca-opt")
        else f"cca-opt report --out {args.out} --{args.preset}"
    )
    start = time.perf_counter()
    build(args.out, args.preset, args.workers, args.scheduler, progress=not args.no_progress, command=command)
    out = Path(args.out)
    print(f"wrote {out / 'report.md'} and {out / 'results.json'} in {time.perf_counter() - start:.0f} s")
    return 0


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
            text = agreement.markdown(data)
        elif name == "figures":
            data = {
                "fig7": paper_figures.fig7(cfg, ex),
                "fig8": paper_figures.fig8(cfg),
                "fig9": paper_figures.fig9(cfg, ex),
            }
            paper_figures.plot_fig7(data["fig7"], outdir)
            paper_figures.plot_fig8(data["fig8"], outdir)
            paper_figures.plot_fig9(data["fig9"], outdir)
            text = paper_figures.markdown(data["fig7"], data["fig8"], data["fig9"])
        elif name == "accuracy":
            data = accuracy.run(cfg)
            accuracy.plot(data, outdir)
            text = accuracy.markdown(data)
        else:
            data = closed_loop.run(cfg, ex)
            closed_loop.plot(data, outdir)
            text = closed_loop.markdown(data)
    (outdir / f"{name}.json").write_text(json.dumps(data, indent=1, default=jsonable))
    (outdir / f"{name}.md").write_text(text + "\n")
    return text


def add_validate_parser(sub) -> None:
    """Register ``cca-opt validate PART``."""
    from ..cli import count

    p = sub.add_parser("validate", help="run one part of the report and print it")
    p.add_argument("part", choices=PARTS)
    p.add_argument("--out", default="report", help="output directory, created if needed (default: report)")
    p.add_argument("--full", dest="preset", action="store_const", const="full", default="quick",
                   help="the full preset's sizes (default: the quick preset's)")
    p.add_argument("--workers", type=count(1), default=None, help="local worker processes (default: all cores)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="a Dask scheduler to run the sweeps on")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(
        func=lambda a: print(run_part(a.part, a.out, a.preset, a.workers, a.scheduler, not a.no_progress)) or 0,
        check=_check,
    )


def script(part: str | None = None) -> int:
    """Entry of the scripts in ``validation/``: the report, or one part of it."""
    from ..cli import main

    argv = sys.argv[1:]

    return main(["report", *argv] if part is None else ["validate", part, *argv])
