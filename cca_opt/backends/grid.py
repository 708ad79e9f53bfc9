"""``grid``: the paper's exhaustive lattice searches (model §5).

FCCA: every pair of the two robots' polar lattices, O(a^4), evaluated in chunks of
rows so that memory stays bounded whatever the resolution. DCCA: stage 1 over the
lattice of ``RV_AB``, stage 2 over the lattice of ``RV_A``, O(2 a^2).

A pair is admissible on a side when ``n_side . (V_A - V_B) <= 0`` (the half-plane
form of "outside the CVO"); each side's best is found, and the sides are compared
with the tie-break. Exact ties inside one side are broken by a role-invariant key,
so that the swapped encounter selects the swapped pair.
Formulation: ``formulations/grid_references.md``; tests: ``tests/test_grid.py``.
"""

from __future__ import annotations

import numpy as np

from ..encounter import Encounter
from ..evaluation import relative_evaluation, robot_cost
from ..geometry import CVO, SIDES, choose_side, unit
from ..lattice import polar_lattice
from ..solve import Candidate

#: Number of pair evaluations held in memory at once by the FCCA search
#: (about 8 MB per float64 temporary).
CHUNK_PAIRS = 1 << 20
#: Relative tolerance under which two lattice values count as an exact tie.
_EXACT_TIE = 1e-12


def solve(method: str, encounter: Encounter, geometry: CVO, options: dict) -> Candidate:
    """Run the grid search of ``method`` ("fcca" or "dcca")."""
    if method == "fcca":
        return fcca(encounter, geometry, options["resolution"], options["tie_break"], options["tie_tol"])
    return dcca(
        encounter,
        geometry,
        options["resolution"],
        options["relative"],
        options["tie_break"],
        options["tie_tol"],
    )


def _tie_bound(best: float) -> float:
    """Largest value that ties exactly with ``best``."""
    return best + _EXACT_TIE * max(1.0, abs(best))


def _pick(values: np.ndarray, keys: np.ndarray) -> int:
    """Index of the minimum of ``values``, exact ties broken by the smallest key row."""
    tied = np.flatnonzero(values <= _tie_bound(values.min()))
    if tied.size == 1:
        return int(tied[0])
    rounded = np.round(keys[tied], 9)
    order = np.lexsort(rounded.T[::-1])
    return int(tied[order[0]])


def _pair_keys(geometry: CVO, v_a: np.ndarray, v_b: np.ndarray) -> np.ndarray:
    """Role-invariant key of velocity pairs.

    The mean velocity, then ``V_A - V_B`` in the CVO's frame: both are unchanged when
    A and B swap roles.
    """
    mean = 0.5 * (v_a + v_b)
    rel = v_a - v_b
    return np.column_stack([mean, rel @ geometry.axis, rel @ unit(geometry.phi + np.pi / 2)])


def fcca(encounter: Encounter, geometry: CVO, resolution: int, tie_break: str, tie_tol: float) -> Candidate:
    """Exhaustive FCCA search over all lattice pairs (O(a^4) in time, chunked in memory)."""
    lat_a = polar_lattice(resolution, encounter.v_max_a)
    lat_b = polar_lattice(resolution, encounter.v_max_b)
    j_a = robot_cost(encounter, "a", lat_a)
    j_b = robot_cost(encounter, "b", lat_b)
    s_a = {side: lat_a @ geometry.normal(side) for side in SIDES}
    s_b = {side: lat_b @ geometry.normal(side) for side in SIDES}
    rows = max(1, CHUNK_PAIRS // len(lat_b))
    best = {side: np.inf for side in SIDES}
    found: dict[str, list] = {side: [] for side in SIDES}  # (value, i, j) within a tie of best
    for lo in range(0, len(lat_a), rows):
        hi = min(lo + rows, len(lat_a))
        total = j_a[lo:hi, None] + j_b[None, :]
        for side in SIDES:
            vals = np.where(s_a[side][lo:hi, None] <= s_b[side][None, :], total, np.inf)
            m = vals.min()
            if not np.isfinite(m) or (np.isfinite(best[side]) and m > _tie_bound(best[side])):
                continue
            best[side] = min(best[side], m)
            i, j = np.nonzero(vals <= _tie_bound(m))
            found[side].extend(zip(vals[i, j], i + lo, j))
    picks = {}
    for side in SIDES:
        cand = [(v, i, j) for v, i, j in found[side] if v <= _tie_bound(best[side])]
        vals = np.array([c[0] for c in cand])
        ii = np.array([c[1] for c in cand])
        jj = np.array([c[2] for c in cand])
        k = _pick(vals, _pair_keys(geometry, lat_a[ii], lat_b[jj]))
        picks[side] = (ii[k], jj[k])
    side = choose_side(best, tie_break, tie_tol)
    i, j = picks[side]
    n = len(lat_a)
    return Candidate(
        lat_a[i].copy(),
        lat_b[j].copy(),
        side,
        extras={
            "resolution": resolution,
            "lattice_points": n,
            "pairs_evaluated": n * len(lat_b),
            "side_costs": {s: float(best[s]) for s in SIDES},
        },
    )


def dcca(
    encounter: Encounter, geometry: CVO, resolution: int, relative: str, tie_break: str, tie_tol: float
) -> Candidate:
    """Two-stage DCCA search: ``v*`` on the lattice of ``RV_AB``, then ``V_A`` on that of ``RV_A``."""
    lat_rel = polar_lattice(resolution, encounter.v_max_a + encounter.v_max_b)
    j_rel = relative_evaluation(encounter, lat_rel, relative)
    admissible = {side: lat_rel @ geometry.normal(side) <= 0.0 for side in SIDES}
    best = {side: float(j_rel[admissible[side]].min()) for side in SIDES}  # the origin is in both
    side = choose_side(best, tie_break, tie_tol)
    idx = np.flatnonzero(admissible[side])
    rel_keys = np.column_stack([lat_rel[idx] @ geometry.axis, lat_rel[idx] @ unit(geometry.phi + np.pi / 2)])
    order = np.lexsort((*np.round(rel_keys, 9).T[::-1], j_rel[idx]))
    lat_a = polar_lattice(resolution, encounter.v_max_a)
    j_a = robot_cost(encounter, "a", lat_a)
    tried = 0
    for k in order:
        tried += 1
        v_star = lat_rel[idx[k]]
        v_b = lat_a - v_star
        ok = np.flatnonzero(np.hypot(v_b[:, 0], v_b[:, 1]) <= encounter.v_max_b * (1 + 1e-12))
        if ok.size:
            break
    total = j_a[ok] + robot_cost(encounter, "b", v_b[ok])
    pick = _pick(total, _pair_keys(geometry, lat_a[ok], v_b[ok]))
    i = ok[pick]
    return Candidate(
        lat_a[i].copy(),
        v_b[i].copy(),
        side,
        extras={
            "resolution": resolution,
            "relative": relative,
            "lattice_points": len(lat_rel),
            "relative_velocity": v_star.tolist(),
            "stage1_value": float(j_rel[idx[order[tried - 1]]]),
            "stage1_candidates_tried": tried,
            "side_values": best,
        },
    )
