"""cca_opt: cooperative collision avoidance (Abe & Matsuo, IAV 2004) as optimisation programs.

Quick use::

    import cca_opt
    enc = cca_opt.paper_encounter(beta=3.14159, distance=5.0)   # face to face
    sol = cca_opt.solve(enc, method="fcca", backend="auto")
    sol.v_a, sol.v_b, sol.side, sol.cost
"""

from __future__ import annotations

from .exceptions import BackendNotFound, CCAError, ProblemError, SolverError
from .fleet.controller import Command, Controller
from .fleet.decision import Decision, decide, decide_many
from .fleet.joint import FleetSolution, solve_fleet
from .fleet.obstacles import Obstacle
from .fleet.robots import Fleet
from .pair.encounter import Encounter, paper_encounter
from .pair.evaluation import cost
from .pair.geometry import PIECES, SIDES, cvo
from .pair.registry import AUTO_ORDER, METHODS, available_backends
from .pair.solution import FEASIBILITY_TOL, Solution
from .pair.solve import solve, solve_many
from .status import STATUSES

__version__ = "0.1.0"

__all__ = [
    "AUTO_ORDER",
    "FEASIBILITY_TOL",
    "METHODS",
    "PIECES",
    "SIDES",
    "STATUSES",
    "BackendNotFound",
    "Command",
    "Controller",
    "Decision",
    "Fleet",
    "FleetSolution",
    "Obstacle",
    "CCAError",
    "Encounter",
    "ProblemError",
    "Solution",
    "SolverError",
    "available_backends",
    "cost",
    "cvo",
    "decide",
    "decide_many",
    "paper_encounter",
    "solve",
    "solve_fleet",
    "solve_many",
]
