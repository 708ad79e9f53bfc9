"""``cca-opt simulate``."""

from __future__ import annotations

import json


def add_simulate_parser(sub) -> None:
    """Register the ``simulate`` sub-command."""
    p = sub.add_parser("simulate", help="run one closed-loop two-robot encounter and print its metrics")
    p.add_argument(
        "--scenario", default="orthogonal", help="orthogonal, face_to_face, aslant or crossing:<degrees>"
    )
    p.add_argument("--method", default="fcca", help="fcca, dcca, scca or orca")
    p.add_argument("--backend", default="auto")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--noise", type=float, default=0.05, help="noise coefficient N (sigma = N l^2)")
    p.add_argument("--margin", type=float, default=0.0, help="radius inflation kappa (in sigma)")
    p.add_argument("--hysteresis", type=float, default=0.0, help="side hysteresis threshold")
    p.add_argument("--options", default="", help="solver options as JSON, e.g. '{\"resolution\": 16}'")
    p.add_argument("--plot", default=None, help="write the trajectory plot to this PNG")
    p.add_argument("--save", default=None, help="write the run to this .npz or .json")
    p.set_defaults(func=run)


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

    opts = json.loads(args.options) if args.options else {}
    result = simulate(
        args.scenario,
        args.method,
        args.backend,
        seed=args.seed,
        noise=args.noise,
        margin=args.margin,
        hysteresis=args.hysteresis,
        **opts,
    )
    cfg = result.config
    print(
        f"scenario {result.scenario.name}, method {cfg['method']}, backend {cfg['backend']}, "
        f"seed {cfg['seed']}, noise {cfg['noise']:g}, margin {cfg['margin']:g}, "
        f"hysteresis {cfg['hysteresis']:g}"
    )
    print(format_metrics(result.metrics))
    if args.plot:
        from .plot import plot_run

        plot_run(result, args.plot)
        print(f"plot: {args.plot}")
    if args.save:
        print(f"saved: {result.save(args.save)}")
    return 0
