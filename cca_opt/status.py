"""The package's status vocabulary, shared by every backend (each maps its solver's statuses here)."""

#: Solved and certified: the gap to a lower bound of the exact program is within tolerance
#: (``extras["certificate"]``). A grid's answer is optimal only when its gap is within tolerance too.
OPTIMAL = "optimal"
#: Checked against every constraint, and optimal within its own method only: a grid's lattice optimum
#: whose gap to the exact program's bound exceeds the tolerance (``extras["certificate"]`` gives it),
#: or SCCA's closed form (a rule, not an optimiser of the FCCA cost: no certificate).
FEASIBLE = "feasible"
#: Feasible, but not certified optimal: the solver stopped at reduced accuracy, or the
#: gap to the lower bound exceeds the tolerance (``extras["certificate"]`` gives it).
INACCURATE = "inaccurate"
#: Fleets, decentralised: the robot's CCA pieces (or its obstacles' pieces) had no common point
#: within its safety rows; the answer keeps every safety row and minimises the largest weighted
#: violation of those pieces (``formulations/decentralised.md``).
RELAXED = "relaxed"
#: Fleets, decentralised: a non-cooperative agent alone closes the gap within the step, so no velocity
#: keeps clear of it; the answer keeps every other safety row and minimises the agent rows' violation.
EXPOSED = "exposed"
#: Fleets, decentralised: the robot already overlaps a robot or an obstacle; it separates as fast as
#: its safety rows allow (their least violation when it cannot clear the overlap within the step).
OVERLAP = "overlap"
#: Fleets, decentralised: a non-cooperative robot, which keeps its velocity.
PASSIVE = "passive"
#: Statuses a returned solution or decision can carry; failures raise :class:`~cca_opt.SolverError`.
STATUSES = (OPTIMAL, FEASIBLE, INACCURATE, RELAXED, EXPOSED, OVERLAP, PASSIVE)
#: ``SolverError.status``: the solver failed (its own status is in ``extras["solver_status"]``).
FAILED = "failed"
#: ``SolverError.status``: the solver's point failed the feasibility check.
INFEASIBLE = "infeasible"
