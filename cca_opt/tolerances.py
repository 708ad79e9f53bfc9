"""The package's relative tolerances, in one place, and the one scaling they share.

Every tolerance below is relative: a difference ``x - y`` is within ``tol`` when
``x - y <= tol * relative_scale(x, y)``, ``relative_scale`` being ``max(1, |x|, |y|, ...)``
over the values compared (a cost near zero is judged in absolute terms, a large one in
relative terms). The compiled kernels (:mod:`cca_opt.pair._dual_kernel`) write the same
scaling inline, since they cannot call Python.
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


def relative_scale(*values) -> float:
    """``max(1, |value|, ...)``: what every relative tolerance of the package multiplies."""
    return max([1.0] + [abs(float(v)) for v in values])
