"""The ``cca-opt`` command line: solve, simulate, validate, report and benchmark CCA decisions.

Every bad argument ends in one line, ``cca-opt: error: ...``, naming the argument
and what is allowed, with exit status 2, before any long work starts; so does a
missing optional package, with the ``pip install`` line that adds it.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import os
import re
import socket
import sys
from pathlib import Path

import numpy as np

from . import __version__, registry
from ._jsonio import read_object
from .exceptions import ProblemError

#: The optional packages each kind of output needs, and the extra that installs them.
EXTRAS = {
    "matplotlib": "report",
    "tqdm": "report",
    "scipy": "clarabel",
    "pyrvo": "peer",
    "distributed": "dist",
    "PIL": "report",
}


class UsageError(Exception):
    """A bad command-line argument, found before any work; printed as one line, exit status 2."""


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (``cca-opt: error: ...``) and exit status 2."""

    def error(self, message):  # noqa: D102 - argparse's hook
        raise UsageError(message)


def require(*packages: str, what: str) -> None:
    """Raise :class:`UsageError` naming the extra if a package that ``what`` needs is missing."""
    missing = [p for p in packages if importlib.util.find_spec(p) is None]
    if missing:
        extras = sorted({EXTRAS.get(p, "all") for p in missing})
        raise UsageError(
            f"{what} needs {', '.join(missing)}, which is not installed: "
            + " or ".join(f"pip install 'cca_opt[{e}]'" for e in extras)
        )


_ANGLE = re.compile(r"^\s*([+-]?)\s*(\d*\.?\d*(?:[eE][+-]?\d+)?)?\s*\*?\s*(pi)?\s*(?:/\s*(\d+\.?\d*))?\s*$")


def angle(text: str) -> float:
    """A number of radians: ``1.57``, ``pi``, ``-pi/2``, ``3pi/4``, ``0.5*pi`` (an argparse type)."""
    m = _ANGLE.match(text)
    if m and (m.group(2) or m.group(3)):
        sign, num, pi, den = m.groups()
        try:
            value = (float(num) if num else 1.0) * (math.pi if pi else 1.0) / (float(den) if den else 1.0)
        except ValueError:
            value = math.nan
        if math.isfinite(value):
            return -value if sign == "-" else value
    raise argparse.ArgumentTypeError(f"expected an angle in radians such as 1.57, pi, -pi/2 or 3pi/4, got {text!r}")


def vector(text: str) -> list[float]:
    """Two finite numbers ``x,y`` (an argparse type)."""
    parts = text.split(",")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != 2 or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"expected two finite numbers 'x,y', got {text!r}")
    return values


def _finite_float(text: str, strict: bool) -> float:
    """A finite number > 0 (``strict``) or >= 0, else :class:`argparse.ArgumentTypeError`."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and (value > 0 if strict else value >= 0)):
        raise argparse.ArgumentTypeError(f"expected a number {'>' if strict else '>='} 0, got {text!r}")
    return value


def positive_float(text: str) -> float:
    """A finite number > 0 (an argparse type)."""
    return _finite_float(text, True)


def nonnegative_float(text: str) -> float:
    """A finite number >= 0 (an argparse type)."""
    return _finite_float(text, False)


def count(low: int):
    """An argparse type: an integer >= ``low``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = low - 1
        if value < low:
            raise argparse.ArgumentTypeError(f"expected an integer >= {low}, got {text!r}")
        return value

    parse.__name__ = f"integer >= {low}"
    return parse


def json_object(text: str) -> dict:
    """A JSON object such as ``'{"resolution": 16}'`` (an argparse type)."""
    try:
        value = json.loads(text) if text else {}
    except json.JSONDecodeError as exc:
        raise argparse.ArgumentTypeError(
            f"expected a JSON object such as '{{\"resolution\": 16}}' (keys in double quotes), got {text!r} ({exc.msg})"
        ) from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError(f"expected a JSON object {{...}}, got {type(value).__name__} {text!r}")
    return value


def output_file(path: str, option: str, suffixes: tuple[str, ...]) -> Path:
    """Check, before any work, that ``path`` has one of ``suffixes`` and that its folder is writable."""
    p = Path(path)
    if p.suffix not in suffixes:
        raise UsageError(f"{option} must end in {' or '.join(suffixes)}, got {path!r}")
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.is_dir():
        raise UsageError(f"{option}: folder {str(folder)!r} does not exist")
    if not os.access(folder, os.W_OK):
        raise UsageError(f"{option}: folder {str(folder)!r} is not writable")
    return p


def output_dir(path: str, option: str) -> Path:
    """Create ``path`` (and its parents) now, or raise :class:`UsageError` saying why not."""
    p = Path(path)
    try:
        p.mkdir(parents=True, exist_ok=True)
        probe = p / ".cca-opt-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise UsageError(f"{option}: cannot write to {path!r} ({exc.strerror or exc})") from None
    return p


def scheduler_address(address: str | None) -> str | None:
    """Check that a Dask scheduler answers at ``address`` (2 s), before any work."""
    if address is None:
        return None
    require("distributed", what="--scheduler")
    m = re.match(r"^(?:tcp://)?([^:/]+):(\d+)$", address)
    if not m:
        raise UsageError(f"--scheduler must be an address such as tcp://127.0.0.1:8786, got {address!r}")
    try:
        with socket.create_connection((m.group(1), int(m.group(2))), timeout=2.0):
            pass
    except OSError as exc:
        raise UsageError(f"--scheduler: no Dask scheduler answers at {address} ({exc.strerror or exc})") from None
    return address if address.startswith("tcp://") else f"tcp://{address}"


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
        from .sim.orca import ORCA_OPTIONS

        print("orca (cca-opt simulate --method orca, pyrvo):")
        for name, opt in ORCA_OPTIONS.items():
            print(f"      {name:<13} {opt.describe()}")
    return 0


def _encounter_from(args):
    from .encounter import Encounter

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
    from .solve import solve

    enc = _encounter_from(args)
    sol = solve(enc, args.method, args.backend, **args.options)
    out = sol.to_dict()
    out["residuals"] = sol.residuals(enc)
    print(json.dumps(out, indent=2, default=lambda o: o.tolist() if isinstance(o, np.ndarray) else str(o)))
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

    from .sim.cli import add_crowd_parser, add_simulate_parser
    from .validation.commands import (
        add_bench_parser,
        add_crowd_bench_parser,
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


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
