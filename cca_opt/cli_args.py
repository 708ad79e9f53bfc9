"""Argument types and checks of the ``cca-opt`` command line, shared by every sub-command.

Each raises :class:`UsageError` or :class:`argparse.ArgumentTypeError`, printed by
:func:`cca_opt.cli.main` as one line with exit status 2, before any work.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import os
import re
import socket
import tempfile
from pathlib import Path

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
        if den is not None and float(den) == 0.0:
            raise argparse.ArgumentTypeError(f"expected an angle in radians such as 1.57, pi, -pi/2 or 3pi/4, got "
                                             f"{text!r} (its denominator is 0)")  # fmt: skip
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
    try:  # a file made there and removed (the access test alone passes a superuser, and special folders)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".cca-opt-write-test"):
            pass
    except OSError as exc:
        raise UsageError(f"{option}: cannot write to folder {str(folder)!r} ({exc.strerror or exc})") from None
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
