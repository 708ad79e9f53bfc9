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

from ..batch import EncounterBatch
from ..encounter import Encounter
from ..evaluation import relative_evaluation, robot_cost
from ..geometry import CVO, SIDES, choose_side, cvo, unit
from ..lattice import polar_lattice, unit_lattice
from ..solve import Candidate

#: Number of pair evaluations held in memory at once by the FCCA search
#: (about 8 MB per float64 temporary).
CHUNK_PAIRS = 1 << 20
#: Relative tolerance under which two lattice values count as an exact tie.
_EXACT_TIE = 1e-12
#: A lattice relative velocity is admissible on a side when ``n . v <= ADMIT_TOL (Vmax_A +
#: Vmax_B)``. Lattice pairs whose relative velocity is exactly on the half-plane's
#: boundary (the apex above all: the robots' lattices share points wherever
#: ``Vmax_A m_A = Vmax_B m_B``) come out a few ulps to either side depending on which
#: robot solves; the slack admits them in both robots' searches alike, so both pick
#: the same pair. It is far below the feasibility check's tolerance (1e-6 m/s).
ADMIT_TOL = 1e-12


def solve_batch(method: str, encounters: list, options: dict) -> list[Candidate]:
    """Run the grid search of ``method`` on many encounters (FCCA vectorised over them)."""
    if method == "fcca":
        return fcca_batch(encounters, options["resolution"], options["tie_break"], options["tie_tol"])
    return [solve(method, e, cvo(e), options) for e in encounters]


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
    return best + _EXACT_TIE * np.maximum(1.0, np.abs(best))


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
    """Exhaustive FCCA search over all lattice pairs of one encounter."""
    return fcca_batch([encounter], resolution, tie_break, tie_tol)[0]


def fcca_batch(encounters, resolution: int, tie_break: str, tie_tol: float) -> list[Candidate]:
    """Exhaustive FCCA search over all lattice pairs, vectorised over encounters.

    O(a^4) pair evaluations per encounter; encounters are processed in groups and
    rows of A's lattice in blocks, so that at most :data:`CHUNK_PAIRS` pairs are held
    at once whatever the resolution or the number of encounters.
    """
    base = unit_lattice(resolution)
    n = len(base)
    group = max(1, CHUNK_PAIRS // (n * n))
    rows = n if group > 1 else max(1, CHUNK_PAIRS // n)
    out = []
    for g0 in range(0, len(encounters), group):
        encs = encounters[g0 : g0 + group]
        geos = [cvo(e) for e in encs]
        E = EncounterBatch.of(encs)
        lat_a = E.v_max_a[:, None, None] * base  # (G, n, 2), as polar_lattice(a, Vmax_A)
        lat_b = E.v_max_b[:, None, None] * base
        j_a = np.stack([robot_cost(e, "a", la) for e, la in zip(encs, lat_a)])
        j_b = np.stack([robot_cost(e, "b", lb) for e, lb in zip(encs, lat_b)])
        slack = ADMIT_TOL * (E.v_max_a + E.v_max_b)[:, None]
        s_a = {s: np.stack([la @ g.normal(s) for la, g in zip(lat_a, geos)]) - slack for s in SIDES}
        s_b = {s: np.stack([lb @ g.normal(s) for lb, g in zip(lat_b, geos)]) for s in SIDES}
        best = {s: np.full(len(encs), np.inf) for s in SIDES}
        found = {s: [[] for _ in encs] for s in SIDES}  # per encounter: (value, i, j) near its best
        for lo in range(0, n, rows):
            hi = min(lo + rows, n)
            total = j_a[:, lo:hi, None] + j_b[:, None, :]
            for side in SIDES:
                vals = np.where(s_a[side][:, lo:hi, None] <= s_b[side][:, None, :], total, np.inf)
                m = vals.min(axis=(1, 2))
                keep = np.isfinite(m) & ~(m > _tie_bound(best[side]))
                if not keep.any():
                    continue
                best[side] = np.where(keep, np.minimum(best[side], m), best[side])
                bound = np.where(keep, _tie_bound(m), -np.inf)
                g, i, j = np.nonzero(vals <= bound[:, None, None])
                for gg, ii, jj, v in zip(g, i + lo, j, vals[g, i, j]):
                    found[side][gg].append((v, ii, jj))
        for k, geo in enumerate(geos):
            bests = {s: float(best[s][k]) for s in SIDES}
            picks = {}
            for side in SIDES:
                cand = [c for c in found[side][k] if c[0] <= _tie_bound(bests[side])]
                ii = np.array([c[1] for c in cand])
                jj = np.array([c[2] for c in cand])
                pick = _pick(np.array([c[0] for c in cand]), _pair_keys(geo, lat_a[k][ii], lat_b[k][jj]))
                picks[side] = (ii[pick], jj[pick])
            side = choose_side(bests, tie_break, tie_tol)
            i, j = picks[side]
            out.append(Candidate(lat_a[k][i].copy(), lat_b[k][j].copy(), side, extras={
                "resolution": resolution, "lattice_points": n, "pairs_evaluated": n * n,
                "side_costs": bests}))  # fmt: skip
    return out


def dcca(
    encounter: Encounter, geometry: CVO, resolution: int, relative: str, tie_break: str, tie_tol: float
) -> Candidate:
    """Two-stage DCCA search: ``v*`` on the lattice of ``RV_AB``, then ``V_A`` on that of ``RV_A``."""
    lat_rel = polar_lattice(resolution, encounter.v_max_a + encounter.v_max_b)
    j_rel = relative_evaluation(encounter, lat_rel, relative)
    slack = ADMIT_TOL * (encounter.v_max_a + encounter.v_max_b)
    admissible = {side: lat_rel @ geometry.normal(side) <= slack for side in SIDES}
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
