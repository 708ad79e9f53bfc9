"""The ``cca-opt`` command line."""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from . import registry


def _floats(text: str) -> list[float]:
    return [float(x) for x in text.split(",")]


def _cmd_backends(args) -> int:
    avail = registry.available_backends()
    for method in registry.METHODS:
        rows = []
        for name in registry.AUTO_ORDER[method]:
            spec = registry.BACKENDS[name]
            state = "installed" if name in avail[method] else f"missing: pip install 'cca_opt[{spec.extra}]'"
            rows.append(f"  {name:<9} {state:<44} {spec.doc}")
            if args.options:
                for opt_name, opt in registry.options_of(method, name).items():
                    rows.append(f"      {opt_name:<13} default {opt.default!r:<8} {opt.doc}")
        print(f"{method}:")
        print("\n".join(rows))
    return 0


def _cmd_solve(args) -> int:
    from .encounter import Encounter
    from .solve import solve

    enc = Encounter(
        p_a=_floats(args.p_a),
        p_b=_floats(args.p_b),
        v_a=_floats(args.v_a),
        v_b=_floats(args.v_b),
        r_a=args.r_a,
        r_b=args.r_b,
    )
    opts = json.loads(args.options) if args.options else {}
    sol = solve(enc, args.method, args.backend, **opts)
    out = sol.to_dict()
    out["residuals"] = sol.residuals(enc)
    print(json.dumps(out, indent=2, default=lambda o: o.tolist() if isinstance(o, np.ndarray) else str(o)))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``cca-opt``."""
    parser = argparse.ArgumentParser(prog="cca-opt", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("backends", help="list the methods and their backends")
    p.add_argument("--options", action="store_true", help="also list each backend's options and defaults")
    p.set_defaults(func=_cmd_backends)

    p = sub.add_parser("solve", help="solve one encounter and print the solution as JSON")
    p.add_argument(
        "--p-a", default="-5,0", help="position of A, x,y [m] (write --p-a=-5,0 for a leading minus)"
    )
    p.add_argument("--p-b", default="5,0")
    p.add_argument("--v-a", default="1,0", help="previous velocity of A, 'x,y' [m/s]")
    p.add_argument("--v-b", default="-1,0")
    p.add_argument("--r-a", type=float, default=0.0, help="desired direction of A [rad]")
    p.add_argument("--r-b", type=float, default=float(np.pi))
    p.add_argument("--method", default="fcca", choices=registry.METHODS)
    p.add_argument("--backend", default="auto")
    p.add_argument("--options", default="", help="backend options as JSON, e.g. '{\"resolution\": 32}'")
    p.set_defaults(func=_cmd_solve)

    from .sim.cli import add_simulate_parser
    from .validation.report import add_parser as add_report_parser
    from .validation.report import add_validate_parser

    add_simulate_parser(sub)
    add_report_parser(sub)
    add_validate_parser(sub)
    from .validation.bench import add_parser as add_bench_parser

    add_bench_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``cca-opt`` console script."""
    from .exceptions import CCAError

    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except CCAError as exc:
        print(f"cca-opt: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
