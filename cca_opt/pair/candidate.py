"""What a backend hands back before it is certified, costed and verified.

Backends import these from here, and :mod:`cca_opt.pair.solve`, which loads the backends,
turns them into :class:`~cca_opt.Solution`; the dependency runs one way.

The ``extras`` of every candidate follow one schema (:data:`EXTRAS`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..status import OPTIMAL
from .evaluation import cost

#: The keys a backend may put in ``extras``, each defined once.
EXTRAS = {
    "own_optimum": "True: the own optima predict no collision and are the answer; no program solved",
    "overlap": "True: the robots touch or overlap; the answer is the separating program's (piece 'apart')",
    "piece_costs": "FCCA cost J_A + J_B of each piece's optimum (None: not solved, see 'pruned')",
    "piece_values": "DCCA stage-1 value of each piece's optimum (None: not solved)",
    "piece_bounds": "closed-form lower bound of each piece's value, used to order and prune the pieces",
    "pruned": "pieces not solved because their bound shows they cannot win",
    "solver_time": "seconds inside the solver package's solve calls (wall time around each call), summed",
    "solver_calls": "per call into the solver: program, package status ('solver_status'), iterations, time",
    "certificate": "lower_bound, gap (cost - lower_bound), tolerance and whether the answer was recovered",
    "starts": "IPOPT only: one report per start (label, solver_status, iterations, time, cost, piece)",
    "relative": "DCCA: the stage-1 relative evaluation",
    "relative_velocity": "DCCA: the stage-1 relative velocity v*",
    "resolution": "grids: the lattice resolution a",
    "lattice_points": "grids: points per lattice",
    "pairs_evaluated": "FCCA grid: lattice pairs evaluated",
    "stage1_value": "DCCA grid: the stage-1 value of the chosen v*",
    "stage1_candidates_tried": "DCCA grid: stage-1 lattice points tried before stage 2 was feasible",
    "delta": "SCCA: the common turning angle [rad]",
}


@dataclass
class Candidate:
    """A backend's answer for one encounter, before :func:`cca_opt.pair.solve` checks and costs it."""

    v_a: np.ndarray
    v_b: np.ndarray
    side: str | None
    status: str = OPTIMAL
    extras: dict = field(default_factory=dict)
    #: The solver's multiplier of each solved piece's half-plane, in the original units
    #: (for the certificate's dual bound); empty when the backend has none.
    multipliers: dict = field(default_factory=dict)
    #: ``(v_a, v_b, J)``: the FCCA cost the backend computed already, of the velocities then (as bytes); read only
    #: while ``v_a`` and ``v_b`` are still those (:func:`cost_of`).
    known_cost: tuple | None = None

    def cost_of(self, encounter) -> float:
        """The FCCA cost of the candidate's velocities: the one it carries while they are those, else computed."""
        v_a = np.asarray(self.v_a, dtype=float).reshape(2)
        v_b = np.asarray(self.v_b, dtype=float).reshape(2)
        known = self.known_cost
        if known is not None and known[0] == v_a.tobytes() and known[1] == v_b.tobytes():
            return known[2]
        return float(cost(encounter, v_a, v_b))

    @staticmethod
    def known(v_a, v_b, j: float) -> tuple:
        """The :attr:`known_cost` of velocities ``v_a``, ``v_b`` of cost ``j``."""
        a, b = (np.asarray(v, dtype=float).reshape(2).tobytes() for v in (v_a, v_b))
        return a, b, j


@dataclass
class Candidates:
    """Many candidates as arrays (what a backend's ``solve_batch`` returns)."""

    v_a: np.ndarray  # (N, 2)
    v_b: np.ndarray  # (N, 2)
    side: list  # N pieces (None where none was chosen)
    status: list | None = None  # N statuses; None: all OPTIMAL
    extras: list | None = None  # N dicts

    @classmethod
    def of(cls, candidates: list[Candidate]) -> Candidates:
        """Pack a list of :class:`Candidate`."""
        if not candidates:
            return cls(np.zeros((0, 2)), np.zeros((0, 2)), [], [], [])
        return cls(
            np.array([c.v_a for c in candidates], dtype=float),
            np.array([c.v_b for c in candidates], dtype=float),
            [c.side for c in candidates],
            [c.status for c in candidates],
            [c.extras for c in candidates],
        )
