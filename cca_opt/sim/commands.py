"""The ``simulate`` and ``crowd`` sub-commands of ``cca-opt`` (the closed loops)."""

from __future__ import annotations

import argparse
import dataclasses

from ..cli_args import UsageError, count, json_object, nonnegative_float, output_file, positive_float, require


def _risk(text: str) -> float:
    """A risk: :func:`cca_opt.fleet.estimation.check_risk` on the number (an argparse type)."""
    from ..exceptions import ProblemError
    from ..fleet.estimation import check_risk

    try:
        return check_risk(float(text))
    except (ValueError, ProblemError) as exc:
        message = str(exc) if isinstance(exc, ProblemError) else f"risk must be a number, got {text!r}"
        raise argparse.ArgumentTypeError(message) from None


_risk.__name__ = "risk"


def _perception_arguments(p) -> None:
    p.add_argument("--estimator", default="none", choices=("none", "kalman"),
                   help="none: decide from the latest sample (the paper); kalman: from a Kalman estimate per neighbour")
    p.add_argument("--risk", type=_risk, default=None,
                   help="eps in [0, 0.5): the chance constraint's risk per pair and step (simulate: the radius "
                   "grown by z_(1-eps) standard deviations, default 0: off; crowd: each estimate's error bound, "
                   "default 0.01 under noise, 0 without)")


def add_simulate_parser(sub) -> None:
    """Register the ``simulate`` sub-command."""
    p = sub.add_parser("simulate", help="run one closed-loop two-robot encounter and print its metrics")
    p.add_argument("--scenario", default="orthogonal",
                   help="orthogonal, face_to_face, aslant or crossing:<degrees> (default orthogonal)")
    p.add_argument("--method", default="fcca", help="fcca, dcca, scca or orca (default fcca)")
    p.add_argument("--backend", default="auto", help="a backend of the method, or auto (orca: pyrvo)")
    p.add_argument("--seed", type=count(0), default=0, help="seed of the robots' perception (default 0)")
    p.add_argument("--noise", type=nonnegative_float, default=0.05,
                   help="noise coefficient N, sigma = N l^2 (default 0.05, the paper's)")
    p.add_argument("--kappa", type=nonnegative_float, default=0.0,
                   help="radius inflation kappa, in standard deviations of the perceived distance (default 0)")
    p.add_argument("--hysteresis", type=nonnegative_float, default=0.0,
                   help="side hysteresis threshold in [0, 1) (default 0: off)")
    _perception_arguments(p)
    p.add_argument("--options", type=json_object, default={},
                   help="solver options as a JSON object, e.g. '{\"resolution\": 16}'")
    p.add_argument("--plot", default=None, metavar="FILE.png", help="write the trajectory plot to this PNG")
    p.add_argument("--save", default=None, metavar="FILE", help="write the run to this .npz or .json")
    p.set_defaults(func=run, check=check)


def check(args) -> None:
    """Everything that can be checked before the run."""
    from .scenario import get_scenario

    if args.hysteresis >= 1.0:
        raise UsageError(f"--hysteresis must be a number in [0, 1), got {args.hysteresis:g}")
    if args.plot:
        output_file(args.plot, "--plot", (".png",))
        require("matplotlib", what="--plot")
    if args.save:
        output_file(args.save, "--save", (".npz", ".json"))
    if args.method == "orca":
        require("pyrvo", what="--method orca")
    get_scenario(args.scenario)


def format_metrics(metrics: dict) -> str:
    """The metrics as an aligned two-column table."""
    width = max(map(len, metrics))
    lines = [f"{'metric':<{width}}  value", f"{'-' * width}  -----"]
    for key, value in metrics.items():
        text = f"{value:.6g}" if isinstance(value, float) else str(value)
        lines.append(f"{key:<{width}}  {text}")
    return "\n".join(lines)


def run(args) -> int:
    """Run ``cca-opt simulate``."""
    from .simulate import simulate

    result = simulate(args.scenario, args.method, args.backend, seed=args.seed, noise=args.noise,
                      kappa=args.kappa, hysteresis=args.hysteresis, estimator=args.estimator,
                      risk=args.risk or 0.0, **args.options)  # fmt: skip
    cfg = result.config
    print(
        f"scenario {result.scenario.name}, method {cfg['method']}, backend {cfg['backend']}, "
        f"seed {cfg['seed']}, noise {cfg['noise']:g}, kappa {cfg['kappa']:g}, "
        f"hysteresis {cfg['hysteresis']:g}, estimator {cfg['estimator']}, risk {cfg['risk']:g}"
    )
    print(format_metrics(result.metrics))
    if args.plot:
        from .plot import plot_run

        print(f"plot: {plot_run(result, args.plot)}")
    if args.save:
        print(f"saved: {result.save(args.save)}")
    return 0


def add_crowd_parser(sub) -> None:
    """Register the ``crowd`` sub-command."""
    p = sub.add_parser("crowd", help="run one fleet scenario (CCA, ORCA, barrier certificates or plain VO)")
    p.add_argument("--list", action="store_true", help="list the fleet scenarios and exit")
    p.add_argument("--scenario", default="circle",
                   help="a fleet scenario (--list) or a .json file, which has its own robots: no --n (default circle)")
    p.add_argument("--n", type=count(1), default=None,
                   help="the number of robots of a named scenario; a run that would not fit in this machine's memory, "
                   "or would take over an hour even at the least time a robot's decision was measured to take, is "
                   "refused before its scenario is built")
    p.add_argument("--method", default="fcca", help="fcca, vo, orca or barrier (default fcca)")
    p.add_argument("--backend", default="auto", help="the method's backend (dual, pyrvo, clarabel) or auto")
    p.add_argument("--seed", type=count(0), default=0, help="seed of the perception and of a random scenario")
    p.add_argument("--noise", type=nonnegative_float, default=None,
                   help="noise coefficient N, sigma = N l^2 (default the scenario's); not with --sigma")
    p.add_argument("--sigma", type=nonnegative_float, default=0.0,
                   help="a fixed noise standard deviation [m], instead of --noise's model")
    p.add_argument("--kappa", type=nonnegative_float, default=0.0,
                   help="radius inflation kappa, in standard deviations of each estimate (default 0)")
    _perception_arguments(p)
    p.add_argument("--dt", type=positive_float, default=None,
                   help="the control period [s] (default the scenario's); at most what keeps two robots at full speed "
                   "from closing from beyond the neighbour distance to contact in a step, and a goal robot's step "
                   "within its goal's tolerance (circle: 3 s)")
    p.add_argument("--neighbour-dist", type=positive_float, default=None,
                   help="the neighbour distance [m] (default the scenario's)")
    p.add_argument("--max-neighbours", type=count(0), default=None,
                   help="the neighbours of each robot's intent (default the scenario's)")
    p.add_argument("--options", type=json_object, default={},
                   help="the method's options as a JSON object (fcca, vo: the decision's, below)")
    p.add_argument("--plot", default=None, metavar="FILE.png", help="write the run's picture to this PNG")
    p.add_argument("--animate", default=None, metavar="FILE.gif", help="write an animation of the run to this GIF")
    p.add_argument("--save", default=None, metavar="FILE", help="write the run to this .npz or .json")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on a long run")
    p.add_argument("--kinematics", default=None, choices=("holonomic", "unicycle"),
                   help="unicycle: differential-drive robots (methods fcca and barrier; formulations/unicycle.md)")
    p.set_defaults(func=run_crowd, check=check_crowd)
    p.epilog = decision_options_text()
    p.formatter_class = argparse.RawDescriptionHelpFormatter


def decision_options_text() -> str:
    """The decision's options (``--options`` of fcca and vo), one a line."""
    from ..fleet.decision import OPTIONS

    rows = [f"  {k:<16} {o.describe()}" for k, o in OPTIONS.items()
            if k not in ("reaction_radius", "max_neighbours", "time_step")]  # fmt: skip
    return "the decision's options (fcca, vo; --options '{\"right_of_way\": 0.05}'):\n" + "\n".join(rows)


def check_crowd(args) -> None:
    """Everything that can be checked before the run."""
    from .fleet_scenarios import SCENARIOS, get_fleet_scenario
    from .simulate_fleet import FLEET_METHODS

    if args.list:
        return
    flags = {"time_step": "--dt", "dt": "--dt", "reaction_radius": "--neighbour-dist", "neighbour_dist":
             "--neighbour-dist", "max_neighbours": "--max-neighbours", "seed": "--seed"}
    taken = sorted(set(args.options) & set(flags))
    if taken:
        raise UsageError(f"--options: {taken[0]} is set by {flags[taken[0]]}, not by an option")
    if args.method not in FLEET_METHODS:
        raise UsageError(f"--method must be one of {', '.join(FLEET_METHODS)}, got {args.method!r}")
    if args.kinematics == "unicycle" and args.method not in ("fcca", "barrier"):
        raise UsageError(f"--kinematics unicycle runs with --method fcca or barrier, got {args.method!r}")
    if args.n is not None and args.scenario not in SCENARIOS:
        if not args.scenario.endswith(".json"):
            raise UsageError(f"unknown fleet scenario {args.scenario!r}; scenarios: {', '.join(SCENARIOS)} (or a "
                             ".json file)")  # fmt: skip
        raise UsageError(f"--n sizes a named scenario (--list); {args.scenario!r} has its own robots: leave --n out")
    if args.noise and args.sigma:
        raise UsageError(f"--noise and --sigma are two noise models (sigma = N l^2, or a fixed sigma): give one, "
                         f"got --noise {args.noise:g} and --sigma {args.sigma:g}")  # fmt: skip
    if args.plot:
        output_file(args.plot, "--plot", (".png",))
        require("matplotlib", what="--plot")
    if args.animate:
        output_file(args.animate, "--animate", (".gif",))
        require("matplotlib", "PIL", what="--animate")
    if args.save:
        output_file(args.save, "--save", (".npz", ".json"))
    if args.method == "orca":
        require("pyrvo", what="--method orca")
    if args.method == "barrier":
        require("clarabel", "scipy", what="--method barrier")
    from .fleet_scenarios import planned_size
    from .simulate_fleet import check_dt, check_memory, check_time

    kinds = {"estimating": args.estimator != "none" or bool(args.risk), "unicycle": args.kinematics == "unicycle"}
    planned = planned_size(args.scenario, args.n, args.dt)
    if planned is not None:  # from n and the steps alone, before the scenario's arrays are built
        robots, steps, obstacles = planned
        check_memory(robots, steps, f"the {args.scenario} scenario", obstacles=obstacles, **kinds)
        check_time(args.method, robots, steps, f"the {args.scenario} scenario")
    sc = get_fleet_scenario(args.scenario, n=args.n, seed=args.seed)
    if args.neighbour_dist is not None:
        sc = dataclasses.replace(sc, neighbour_dist=args.neighbour_dist)
    if args.dt is not None:
        sc = dataclasses.replace(sc, dt=args.dt)
        check_dt(sc, "--dt")
    kinds["unicycle"] = kinds["unicycle"] or (args.kinematics is None and sc.fleet.kinematics == "unicycle")
    check_memory(len(sc.fleet), sc.steps, sc.name, obstacles=bool(sc.obstacles), **kinds)
    check_time(args.method, len(sc.fleet), sc.steps, sc.name)


def run_crowd(args) -> int:
    """Run ``cca-opt crowd``."""
    from .fleet_scenarios import SCENARIOS
    from .simulate_fleet import simulate_fleet

    if args.list:
        for name, (_, doc) in SCENARIOS.items():
            print(f"{name:<16} {doc}")
        return 0
    result = simulate_fleet(args.scenario, args.method, args.backend, seed=args.seed, noise=args.noise,
                            sigma=args.sigma, kappa=args.kappa, n=args.n, estimator=args.estimator, risk=args.risk,
                            dt=args.dt, neighbour_dist=args.neighbour_dist, max_neighbours=args.max_neighbours,
                            progress=not args.no_progress, kinematics=args.kinematics, **args.options)  # fmt: skip
    cfg = result.config
    noise = f"sigma {cfg['sigma']:g} m" if cfg["sigma"] else f"noise {cfg['noise']:g}"  # the model the run used
    print(f"scenario {result.scenario.name}, method {cfg['method']}, backend {cfg['backend']}, seed {cfg['seed']}, "
          f"{noise}, estimator {cfg['estimator']}, risk {cfg['risk']:g}")  # fmt: skip
    print(format_metrics(result.metrics))
    if args.plot:
        from .animate import plot_fleet

        print(f"plot: {plot_fleet(result, args.plot)}")
    if args.animate:
        from .animate import animate_fleet

        print(f"animation: {animate_fleet(result, args.animate)}")
    if args.save:
        print(f"saved: {result.save(args.save)}")
    return 0
