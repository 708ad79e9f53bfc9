"""The ``cca-opt`` command line: solve, simulate, validate, report and benchmark CCA decisions.

Every bad argument ends in one line, ``cca-opt: error: ...``, naming the argument
and what is allowed, with exit status 2, before any long work starts; so does a
missing optional package, with the ``pip install`` line that adds it.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

from . import __version__
from ._jsonio import read_object, strict
from .cli_args import Parser, UsageError, angle, json_object, nonnegative_float, positive_float, vector
from .exceptions import ProblemError
from .pair import registry


def _cmd_backends(args) -> int:
    avail = registry.available_backends()
    for method in registry.METHODS:
        rows = []
        for name in registry.AUTO_ORDER[method]:
            spec = registry.BACKENDS[name]
            state = "installed" if name in avail[method] else f"missing: {spec.install_hint()}"
            rows.append(f"  {name:<9} {state:<44} {spec.doc}")
            if args.options:
                for opt_name, opt in registry.options_of(method, name).items():
                    rows.append(f"      {opt_name:<13} {opt.describe()}")
        print(f"{method}:")
        print("\n".join(rows))
    if args.options:
        from .fleet.decision import OPTIONS

        print("decide, decide_many, Controller (cca-opt crowd --method fcca --options ...):")
        for name, opt in OPTIONS.items():
            print(f"      {name:<15} {opt.describe()}")
        from .baselines.orca import ORCA_OPTIONS

        print("orca (cca-opt simulate and crowd --method orca, pyrvo):")
        for name, opt in ORCA_OPTIONS.items():
            print(f"      {name:<13} {opt.describe()}")
    return 0


def _encounter_from(args):
    from .pair.encounter import Encounter

    fields = dict(p_a=args.p_a, p_b=args.p_b, v_a=args.v_a, v_b=args.v_b, r_a=args.r_a, r_b=args.r_b,
                  radius_a=args.radius_a, radius_b=args.radius_b, v_max_a=args.v_max_a, v_max_b=args.v_max_b,
                  w_v=args.w_v, w_e=args.w_e)  # fmt: skip
    if args.encounter:
        try:
            data = read_object(args.encounter, "--encounter", "Encounter fields")
        except ProblemError as exc:
            raise UsageError(str(exc)) from None
        unknown = sorted(set(data) - set(fields))
        if unknown:
            raise UsageError(f"--encounter: unknown field(s) {', '.join(unknown)}; allowed: {', '.join(fields)}")
        fields.update(data)
    return Encounter(**fields)


def _cmd_solve(args) -> int:
    from .pair.solve import solve

    enc = _encounter_from(args)
    sol = solve(enc, args.method, args.backend, **args.options)
    out = sol.to_dict()
    out["residuals"] = sol.residuals(enc)
    print(json.dumps(strict(out), indent=2, default=str, allow_nan=False))  # standard JSON: an infinite horizon "inf"
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``cca-opt``."""
    parser = Parser(prog="cca-opt", epilog="Each command has its own --help.",
                    description="Cooperative collision avoidance (Abe & Matsuo, IAV 2004) as optimisation "
                    "programs: solve, simulate, validate, report and benchmark CCA decisions.")  # fmt: skip
    parser.add_argument("--version", action="version", version=f"cca-opt {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)

    p = sub.add_parser("backends", help="list the methods, their backends and whether each is installed")
    p.add_argument("--options", action="store_true", help="also list each backend's options, defaults and values")
    p.set_defaults(func=_cmd_backends)

    p = sub.add_parser("solve", help="solve one encounter and print the solution as JSON")
    p.add_argument("--p-a", type=vector, default=[-5.0, 0.0], metavar="X,Y",
                   help="position of A [m] (write --p-a=-5,0 for a leading minus; default -5,0)")
    p.add_argument("--p-b", type=vector, default=[5.0, 0.0], metavar="X,Y", help="position of B [m] (default 5,0)")
    p.add_argument("--v-a", type=vector, default=[1.0, 0.0], metavar="X,Y",
                   help="previous velocity of A [m/s] (default 1,0)")
    p.add_argument("--v-b", type=vector, default=[-1.0, 0.0], metavar="X,Y",
                   help="previous velocity of B [m/s] (default -1,0)")
    p.add_argument("--r-a", type=angle, default=0.0, metavar="RAD", help="desired direction of A [rad] (default 0)")
    p.add_argument("--r-b", type=angle, default=math.pi, metavar="RAD",
                   help="desired direction of B [rad]: a number, pi, -pi/2, 3pi/4 (default pi)")
    for robot in ("a", "b"):
        p.add_argument(f"--radius-{robot}", type=positive_float, default=1.0, metavar="M",
                       help=f"radius of {robot.upper()} [m] (default 1)")
        p.add_argument(f"--v-max-{robot}", type=positive_float, default=1.0, metavar="M/S",
                       help=f"speed limit of {robot.upper()} [m/s] (default 1)")
    p.add_argument("--w-v", type=nonnegative_float, default=1.0, help="weight of navigation (default 1)")
    p.add_argument("--w-e", type=positive_float, default=1.0, help="weight of energy (default 1)")
    p.add_argument("--encounter", metavar="FILE.json", default=None,
                   help="a JSON object of Encounter fields; they override the flags above")
    p.add_argument("--method", default="fcca", choices=registry.METHODS)
    p.add_argument("--backend", default="auto", help="a backend of the method (cca-opt backends), or auto")
    p.add_argument("--options", type=json_object, default={},
                   help="backend options as a JSON object, e.g. '{\"resolution\": 32}'")
    p.set_defaults(func=_cmd_solve)

    from .sim.commands import add_crowd_parser, add_simulate_parser
    from .studies.commands import (
        add_bench_parser,
        add_crowd_bench_parser,
        add_pages_parser,
        add_perception_parser,
        add_report_parser,
        add_validate_parser,
    )

    add_simulate_parser(sub)
    add_crowd_parser(sub)
    add_report_parser(sub)
    add_validate_parser(sub)
    add_bench_parser(sub)
    add_crowd_bench_parser(sub)
    add_perception_parser(sub)
    add_pages_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``cca-opt`` console script and of ``python -m cca_opt``."""
    from .exceptions import CCAError

    try:
        args = build_parser().parse_args(argv)
        check = getattr(args, "check", None)
        if check is not None:  # the command's own checks, before any work
            check(args)
        return args.func(args)
    except (UsageError, CCAError) as exc:
        print(f"cca-opt: error: {exc}".splitlines()[0], file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("cca-opt: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader went away (``cca-opt ... | head``): stop quietly, as a filter does
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # the interpreter's last flush must not fail again
        return 141


def script(command: str, *head: str) -> int:
    """Entry of the scripts in ``validation/``: ``cca-opt <command> <head...> <argv...>``."""
    return main([command, *head, *sys.argv[1:]])


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
