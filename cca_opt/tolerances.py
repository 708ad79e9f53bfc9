"""The package's relative tolerances, in one place, and the one scaling they share.

Every tolerance below is relative: a difference ``x - y`` is within ``tol`` when
``x - y <= tol * relative_scale(x, y)``, ``relative_scale`` being ``max(1, |x|, |y|, ...)``
over the values compared (a cost near zero is judged in absolute terms, a large one in
relative terms). The compiled kernels (:mod:`cca_opt.pair._dual_kernel`) write the same
scaling inline, since they cannot call Python. The decision's two after them are shares of a physical
scale instead (a speed limit, a combined radius): how far below zero a number may fall by rounding alone;
the last, the contact judge's, is in metres.
"""

from __future__ import annotations

#: Default tolerance under which two pieces' values count as equal (option ``tie_tol``); above the
#: accuracy of every backend, so that both robots, each solving with itself as A, take the same
#: piece of a tie (:func:`cca_opt.pair.geometry.choose_piece`).
TIE_TOL = 1e-7

#: Default tolerance of the certified optimality gap (option ``gap_tol``, :mod:`cca_opt.pair.certificate`).
GAP_TOL = 1e-7

#: Slack added to the tie tolerance before a piece is pruned by its lower bound, for the solver's error in
#: the value of the piece that was solved (1e-10 in the objective; :func:`cca_opt.pair.backends._pieces.cannot_win`).
PRUNE_SLACK = 1e-9

#: Two lattice values tie exactly (the grid reference's tie-break, :mod:`cca_opt.pair.backends.grid`).
EXACT_TIE = 1e-12

#: The own optima are judged safe when their relative velocity lies in a piece of the CVO within this
#: share of the pair's speed scale ``Vmax_A + Vmax_B`` (:func:`cca_opt.pair.core.own_optima_safe`): the one
#: judge of "do the robots' own optima collide?" for the pair's solve, the crowd's decision and its right of way.
SAFE_TOL = 1e-12

#: A safety row's offset below ``-OVERLAP_TOL Vmax`` means the pair already overlaps (not rounding at contact)
#: (:func:`cca_opt.fleet.decision.decide_many`).
OVERLAP_TOL = 1e-9

#: A gap below 0 by less than this fraction of the combined radius is contact up to rounding, not overlap:
#: what the steps before leave (the robot's program keeps its rows to 1e-10 of the speeds)
#: (:mod:`cca_opt.fleet.pieces`, :mod:`cca_opt.fleet.constraints`).
CONTACT_SLACK = 1e-9

#: The simulators' contact judge, pair and fleet alike (:mod:`cca_opt.sim.records`): a closest approach over a
#: step (continuous in time, :func:`cca_opt.pair.geometry.min_distance`) below the combined radius by more than
#: this counts as a contact [m]; the CCA's answers graze the CVO's edge, so a noise-free pass is tangent to it.
CONTACT_TOL = 1e-6


def relative_scale(*values) -> float:
    """``max(1, |value|, ...)``: what every relative tolerance of the package multiplies."""
    return max([1.0] + [abs(float(v)) for v in values])
