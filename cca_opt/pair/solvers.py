"""The solvers as the layers above the pair take them: one public door to the backends.

The backends (:mod:`cca_opt.pair.backends`) are the pair's own, one module per solver. What the fleet's joint
program (:mod:`cca_opt.fleet.joint`) and the barrier QP (:mod:`cca_opt.baselines.barrier`) use of them is named
here: a :class:`~cca_opt.fleet.joint_program.FleetProgram` through Clarabel or CVXPY, the joint NLP through IPOPT,
and Clarabel's settings and statuses. Each solver is imported only when it is called (an optional extra).
"""

from __future__ import annotations

from .backends import clarabel_, cvxpy_, ipopt_

#: Clarabel's statuses in the package's words (``cca_opt.status``).
CLARABEL_STATUS = clarabel_.STATUS_MAP
#: The offset that makes a piece inactive in the joint NLP's union of pieces (scaled units).
QUIET = ipopt_.QUIET
#: The joint NLP through IPOPT (CasADi): ``fleet_nlp(prog, struct, params, x0, settings) -> (x, status, info)``.
fleet_nlp = ipopt_.fleet_nlp


def clarabel_settings(overrides: dict):
    """Clarabel's ``DefaultSettings`` with the package's defaults and ``overrides`` (checked, named on error)."""
    return clarabel_.solver_settings(overrides)


def solve_fleet_program(backend: str, prog, settings: dict):
    """``prog`` (a :class:`~cca_opt.fleet.joint_program.FleetProgram`) through ``backend``: ``(x, status, info)``.

    ``backend``: ``clarabel`` or ``cvxpy``; ``info["duals"]``: the program's multipliers. Only ``prog``'s fields
    are read: the pair does not import the fleet.
    """
    run = {"clarabel": clarabel_.fleet_program, "cvxpy": cvxpy_.fleet_program}[backend]
    return run(prog, settings)


__all__ = ["CLARABEL_STATUS", "QUIET", "clarabel_settings", "fleet_nlp", "solve_fleet_program"]
