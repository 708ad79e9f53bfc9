"""Where a committed result came from: the command, the package versions, the CPU and the date.

Every JSON that a study writes (``cca-opt report``, ``bench``, ``crowd-bench``, ``perception``)
carries this block under ``"meta"``, so that a number that moves on another machine can be
traced to the machine, the CPU and the versions that made it.
"""

from __future__ import annotations

import datetime
import importlib.metadata
import os
import platform
import shlex
import sys

#: The packages whose versions can move a result.
PACKAGES = ("numpy", "scipy", "numba", "casadi", "clarabel", "cvxpy", "pyrvo", "dask", "distributed", "matplotlib")


def _version(name):
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return None


def versions() -> dict:
    """Versions of Python, cca_opt and the packages that can move a result (None: not installed)."""
    out = {"python": sys.version.split()[0], "cca_opt": _version("cca_opt")}
    out.update({p: _version(p) for p in PACKAGES})
    return out


def cpu() -> str:
    """The CPU's model name (``/proc/cpuinfo``), else what :mod:`platform` knows."""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.lower().startswith(("model name", "hardware", "cpu model")):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def command_line() -> str:
    """The command that is running, as a user would type it (``cca-opt ...`` for the console script)."""
    prog = os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else "python"
    if prog in ("__main__.py", "cli.py"):
        prog = "cca-opt"
    return shlex.join([prog, *sys.argv[1:]])


def provenance(command: str | None = None) -> dict:
    """The ``"meta"`` block of a result: command, versions, CPU, machine and date (UTC)."""
    return {
        "command": command or command_line(),
        "versions": versions(),
        "cpu": cpu(),
        "machine": {"platform": platform.platform(), "machine": platform.machine(), "cpus": os.cpu_count()},
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    }


__all__ = ["PACKAGES", "command_line", "cpu", "provenance", "versions"]
