"""The ``report``, ``validate`` and ``bench`` sub-commands of ``cca-opt`` (argument parsing only)."""

from __future__ import annotations

import json
import time
from pathlib import Path

from ..cli_args import UsageError, count, output_dir, output_file, require, scheduler_address
from ..exceptions import ProblemError
from .configs import FULL, QUICK

#: The parts that ``cca-opt validate`` runs one at a time.
PARTS = ("agreement", "figures", "accuracy", "closed-loop")


def _executor_arguments(p, runs: str, bars: str = "no progress bar") -> None:
    """``--workers``, ``--scheduler`` and ``--no-progress``: where the sub-command's ``runs`` go."""
    p.add_argument("--workers", type=count(1), default=None, help="local worker processes (default: all cores)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help=f"a Dask scheduler (tcp://host:port) to run the {runs} on")  # fmt: skip
    p.add_argument("--no-progress", action="store_true", help=bars)


def _check_report(args) -> None:
    """Everything ``report`` and ``validate`` can check before they start."""
    require("matplotlib", "scipy", "tqdm", "clarabel", "cvxpy", "casadi", what=f"cca-opt {args.command}")
    output_dir(args.out, "--out")
    args.scheduler = scheduler_address(args.scheduler)


def add_report_parser(sub) -> None:
    """Register ``cca-opt report``."""
    p = sub.add_parser("report", help="run the validation and write DIR/report.md and DIR/results.json")
    p.add_argument("--out", default="report", help="output directory, created if needed (default: report)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--quick", dest="preset", action="store_const", const="quick",
                   help=f"the quick report (default): {QUICK['closed_loop_seeds']} seeds per scenario in closed loop")
    g.add_argument("--full", dest="preset", action="store_const", const="full",
                   help=f"the full report: {FULL['closed_loop_seeds']} seeds per scenario in closed loop, "
                   "finer sweeps")
    _executor_arguments(p, "sweeps", "no progress bars")
    p.set_defaults(func=_report, check=_check_report, preset="quick")


def _report(args) -> int:
    from .report import build

    command = f"cca-opt report --out {args.out} --{args.preset}"
    start = time.perf_counter()
    build(args.out, args.preset, args.workers, args.scheduler, progress=not args.no_progress, command=command)
    out = Path(args.out)
    print(f"wrote {out / 'report.md'} and {out / 'results.json'} in {time.perf_counter() - start:.0f} s")
    return 0


def add_validate_parser(sub) -> None:
    """Register ``cca-opt validate PART``."""
    p = sub.add_parser("validate", help="run one part of the report and print it")
    p.add_argument("part", choices=PARTS)
    p.add_argument("--out", default="report", help="output directory, created if needed (default: report)")
    p.add_argument("--full", dest="preset", action="store_const", const="full", default="quick",
                   help="the full preset's sizes (default: the quick preset's)")
    _executor_arguments(p, "sweeps", "no progress bars")
    p.set_defaults(func=_validate, check=_check_report)


def _validate(args) -> int:
    from .report import run_part

    print(run_part(args.part, args.out, args.preset, args.workers, args.scheduler, not args.no_progress))
    return 0


def _check_bench(args) -> None:
    require("clarabel", "cvxpy", "casadi", what="cca-opt bench")
    if args.json:
        output_file(args.json, "--json", (".json",))
    if args.plot:
        require("matplotlib", what="cca-opt bench --plot")
        output_file(args.plot, "--plot", (".png",))
    args.before = None
    if args.compare:  # read before any work: a bad file ends in one line
        from .._jsonio import read_object

        try:
            args.before = read_object(args.compare, "--compare", "a cca-opt bench --json file")
        except ProblemError as exc:
            raise UsageError(str(exc)) from None
        if "decisions" not in args.before:
            raise UsageError(f"--compare: {args.compare!r} is not a cca-opt bench --json file (no 'decisions')")


def add_bench_parser(sub) -> None:
    """Register ``cca-opt bench``."""
    p = sub.add_parser("bench", help="measure decision times, grid memory, simulations and batch throughput")
    p.add_argument("--encounters", type=count(1), default=200, help="seeded encounters (default 200)")
    p.add_argument("--repeats", type=count(1), default=5, help="rounds of every configuration (default 5)")
    p.add_argument("--seed", type=count(0), default=2004, help="seed of the encounters (default 2004)")
    p.add_argument("--json", default=None, metavar="FILE.json", help="also write the raw numbers to this file")
    p.add_argument("--compare", default=None, metavar="FILE.json",
                   help="print every ratio beside this committed run's (docs/bench.json) and flag those worse by more "
                   "than 25 %%")  # fmt: skip
    p.add_argument("--plot", default=None, metavar="FILE.png",
                   help="draw the scaling figure (a crowd step's time against N beside pyrvo's) to this file")
    p.set_defaults(func=_bench, check=_check_bench)


def _bench(args) -> int:
    from .bench import compare, format_compare, format_tables, run

    res = run(args.encounters, args.repeats, args.seed)
    print(format_tables(res))
    if args.plot and "scaling" in res:
        from .bench_fleet import plot_scaling

        plot_scaling(res["scaling"], args.plot)
    if args.before is not None:
        print(f"\nAgainst {args.compare}\n" + format_compare(compare(res, args.before)))
    if args.json:
        from .provenance import provenance

        with open(args.json, "w") as fh:
            json.dump({"meta": provenance(), **res}, fh, indent=1)
    return 0


def _check_json_and_scheduler(args) -> None:
    if args.json:
        output_file(args.json, "--json", (".json",))
    args.scheduler = scheduler_address(args.scheduler)


def _check_crowd_bench(args) -> None:
    require("pyrvo", "clarabel", "scipy", what="cca-opt crowd-bench")
    _check_json_and_scheduler(args)


def add_crowd_bench_parser(sub) -> None:
    """Register ``cca-opt crowd-bench``."""
    p = sub.add_parser("crowd-bench", help="run CCA beside ORCA, the barrier certificates and plain VO on the fleet "
                       "scenarios and print the tables and targets")  # fmt: skip
    g = p.add_mutually_exclusive_group()
    g.add_argument("--quick", dest="preset", action="store_const", const="quick",
                   help="circles of 2-64 robots, 3 jittered seeds (default)")
    g.add_argument("--full", dest="preset", action="store_const", const="full",
                   help="circles of 2-250 robots, 10 jittered seeds (an hour or more on 2 cores)")
    p.add_argument("--noise", action="store_true", help="the noisy benchmark: the circles, a random swap, a crossing, "
                   "the doorway and the Robotarium under the paper's noise, a fixed sensor, one period of latency and "
                   "unsynchronised clocks, each beside its noise-free run (quick: circles of 16 and 32, 3 seeds; "
                   "--full: up to 64, 10 seeds)")
    _executor_arguments(p, "fleets")
    p.add_argument("--json", default=None, metavar="FILE.json", help="also write every run's metrics to this file")
    p.set_defaults(func=_crowd_bench, check=_check_crowd_bench, preset="quick")


def _crowd_bench(args) -> int:
    from .._jsonio import jsonable
    from .executor import Executor

    if args.noise:
        from .crowd_noise import format_tables, run
    else:
        from .crowd import format_tables, run

    with Executor(workers=args.workers, scheduler=args.scheduler, progress=not args.no_progress) as ex:
        res = run(args.preset, ex)
    print(format_tables(res))
    if args.json:
        from .provenance import provenance

        Path(args.json).write_text(json.dumps({"meta": provenance(), **res}, indent=1, default=jsonable))
    return 0


def add_pages_parser(sub) -> None:
    """Register ``cca-opt pages``."""
    p = sub.add_parser("pages", help="render docs/crowds.md, docs/performance.md and the README's result blocks from "
                       "the committed JSON (--check: fail where they differ)")  # fmt: skip
    p.add_argument("--check", dest="dry", action="store_true", help="write nothing; exit 1 if a page differs from its "
                   "JSON")  # fmt: skip
    p.add_argument("--root", default=".", metavar="DIR", help="the repository's folder (default: the current one)")
    p.set_defaults(func=_pages, check=_check_pages)


def _check_pages(args) -> None:
    if not (Path(args.root) / "README.md").exists():
        raise UsageError(f"--root: no README.md in {args.root!r} (run it in the repository's folder)")


def _pages(args) -> int:
    from .pages import stale, write

    if args.dry:
        bad = stale(args.root)
        for p in bad:
            print(f"stale: {p} (run cca-opt pages)")
        return 1 if bad else 0
    for p in write(args.root):
        print(f"wrote {p}")
    return 0


def _check_perception(args) -> None:
    require("pyrvo", "clarabel", "scipy", "matplotlib", what="cca-opt perception")
    if args.out:
        output_dir(args.out, "--out")
    _check_json_and_scheduler(args)


def add_perception_parser(sub) -> None:
    """Register ``cca-opt perception``."""
    p = sub.add_parser("perception", help="the perception study: estimators and safety options against contact, "
                       "progress and impulse, and its targets")  # fmt: skip
    g = p.add_mutually_exclusive_group()
    g.add_argument("--quick", dest="preset", action="store_const", const="quick",
                   help="40 seeds per configuration, the targets on 1,000 seeds per scenario (default)")
    g.add_argument("--full", dest="preset", action="store_const", const="full",
                   help="200 seeds per configuration, every safety option on the fleet")
    p.add_argument("--out", default=None, metavar="DIR", help="also write DIR/perception.md, .json and .png")
    _executor_arguments(p, "runs")
    p.add_argument("--json", default=None, metavar="FILE.json", help="also write the study's numbers to this file")
    p.set_defaults(func=_perception, check=_check_perception, preset="quick")


def _perception(args) -> int:
    from .._jsonio import jsonable
    from .executor import Executor
    from .perception import format_targets, plot, render, run

    with Executor(workers=args.workers, scheduler=args.scheduler, progress=not args.no_progress) as ex:
        res = run(args.preset, ex)
    from .provenance import provenance

    res = {"meta": provenance(), **res}
    text = render(res)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        plot(res, out)
        (out / "perception.md").write_text(text + "\n")
        (out / "perception.json").write_text(json.dumps(res, indent=1, default=jsonable))
    print(text.rsplit("\n\n![", 1)[0])
    print("\nTargets\n" + format_targets(res))
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1, default=jsonable))
    return 0

