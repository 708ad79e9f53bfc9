"""The package's status vocabulary, shared by every backend (each maps its solver's statuses here)."""

#: Solved, and (for the exact backends) certified: the gap to a lower bound is within
#: tolerance. For the grids: the lattice optimum; for ``analytic``: the closed form.
OPTIMAL = "optimal"
#: Feasible, but not certified optimal: the solver stopped at reduced accuracy, or the
#: gap to the lower bound exceeds the tolerance (``extras["certificate"]`` gives it).
INACCURATE = "inaccurate"
#: Fleets, decentralised: the robot's constraints had no common point; the answer
#: minimises their largest violation (obstacles kept where possible).
RELAXED = "relaxed"
#: Fleets, decentralised: the robot's half-planes pinned at its pairs' optima had no common
#: point; the same pieces anchored at the current velocities (the current slack shared) had.
ANCHORED = "anchored"
#: Statuses a returned solution can carry; failures raise :class:`~cca_opt.SolverError`.
STATUSES = (OPTIMAL, INACCURATE, RELAXED, ANCHORED)
#: ``SolverError.status``: the solver failed (its own status is in ``extras["solver_status"]``).
FAILED = "failed"
#: ``SolverError.status``: the solver's point failed the feasibility check.
INFEASIBLE = "infeasible"
