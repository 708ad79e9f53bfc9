"""``grid``: the paper's exhaustive lattice searches (``formulations/model.md`` §5).

FCCA: every pair of the two robots' polar lattices, O(a^4), evaluated in chunks of
rows so that memory stays bounded whatever the resolution. DCCA: stage 1 over the
lattice of ``RV_AB``, stage 2 over the lattice of ``RV_A``, O(2 a^2).

A pair is admissible on a piece when ``n . (V_A - V_B) <= b`` (the half-plane form
of "outside the CVO"); each piece's best is found, and the pieces are compared with
the tie-break. Exact ties inside one piece are broken by a role-invariant key, so
that the swapped encounter selects the swapped pair. The answer is the lattice
optimum; its certificate reports the gap to the continuous program's exact bound.
Formulation: ``formulations/grid_references.md``; tests: ``tests/test_grid.py``.
"""

from __future__ import annotations

import numpy as np

from ... import _validate
from ...exceptions import ProblemError
from ...options import Option, choice
from ...status import FEASIBLE
from ...tolerances import EXACT_TIE
from ..candidate import Candidate
from ..certificate import REPORT
from ..encounter import Encounter
from ..evaluation import RELATIVE_EVALUATIONS, relative_evaluation, robot_cost
from ..geometry import CVO, choose_piece, cvo, unit
from ..lattice import polar_lattice, unit_lattice
from ..programs import RELATIVE_PIECES

#: Largest lattice resolution the grids accept: a lattice holds ``a^2 + 1`` points per
#: robot, and the FCCA search ``(a^2 + 1)^2`` pairs (about 1 s per decision at a = 128).
MAX_RESOLUTION = 1024


def _resolution(name, value):
    a = _validate.integer(name, value, low=1)
    if a > MAX_RESOLUTION:
        raise ProblemError(
            f"{name} must be an integer in 1..{MAX_RESOLUTION} (a lattice of a^2 + 1 points per robot; "
            f"the FCCA search evaluates (a^2 + 1)^2 pairs), got {value!r}"
        )
    return a


_RES = {"resolution": Option(16, _resolution, "lattice resolution a (a^2 + 1 points per robot)",
                             f"an integer in 1..{MAX_RESOLUTION}")}  # fmt: skip
#: Options of this backend, per method.
OPTIONS = {
    "fcca": _RES,
    "dcca": {**_RES, "relative": Option("paper", choice(*RELATIVE_EVALUATIONS), "stage-1 relative evaluation",
                                        "'paper' or 'nearest'")},
}  # fmt: skip
#: The lattice optimum is the answer; FCCA's certificate gives its gap to the continuous optimum.
CERTIFY = {"fcca": REPORT}

#: Number of pair evaluations held in memory at once by the FCCA search
#: (about 8 MB per float64 temporary).
CHUNK_PAIRS = 1 << 20
#: A lattice relative velocity is admissible on a side when ``n . v <= ADMIT_TOL (Vmax_A +
#: Vmax_B)``. Lattice pairs whose relative velocity is exactly on the half-plane's
#: boundary (the apex above all: the robots' lattices share points wherever
#: ``Vmax_A m_A = Vmax_B m_B``) come out a few ulps to either side depending on which
#: robot solves; the slack admits them in both robots' searches alike, so both pick
#: the same pair. It is far below the feasibility check's tolerance (1e-6 m/s).
ADMIT_TOL = 1e-12


def solve_batch(method: str, encounters: list, options: dict) -> list[Candidate]:
    """Run the grid search of ``method`` on many encounters (FCCA vectorised over them)."""
    geos = [cvo(e, options["horizon"], options["separation"]) for e in encounters]
    if method == "fcca":
        return fcca_batch(encounters, geos, options["resolution"], options["tie_break"], options["tie_tol"])
    return [solve(method, e, g, options) for e, g in zip(encounters, geos)]


def solve(method: str, encounter: Encounter, geometry: CVO, options: dict) -> Candidate:
    """Run the grid search of ``method`` ("fcca" or "dcca")."""
    if method == "fcca":
        return fcca_batch([encounter], [geometry], options["resolution"], options["tie_break"],
                          options["tie_tol"])[0]  # fmt: skip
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
    return best + EXACT_TIE * np.maximum(1.0, np.abs(best))  # tolerances.relative_scale, elementwise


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


def fcca_batch(encounters, geos, resolution: int, tie_break: str, tie_tol: float) -> list[Candidate]:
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
    pieces = [p for p in ("left", "right", "front") if any(g.valid[p] for g in geos)]
    for g0 in range(0, len(encounters), group):
        encs = encounters[g0 : g0 + group]
        gs = geos[g0 : g0 + group]
        v_max_a = np.array([e.v_max_a for e in encs])
        v_max_b = np.array([e.v_max_b for e in encs])
        lat_a = v_max_a[:, None, None] * base  # (G, n, 2), as polar_lattice(a, Vmax_A)
        lat_b = v_max_b[:, None, None] * base
        j_a = np.stack([robot_cost(e, "a", la) for e, la in zip(encs, lat_a)])
        j_b = np.stack([robot_cost(e, "b", lb) for e, lb in zip(encs, lat_b)])
        slack = ADMIT_TOL * (v_max_a + v_max_b)[:, None]
        # n . (V_A - V_B) <= b  as  n . V_A - b - slack <= n . V_B  (an invalid piece admits nothing)
        off = {p: np.array([g.offset(p) if g.valid[p] else -np.inf for g in gs])[:, None] for p in pieces}
        s_a = {p: np.stack([la @ g.normal(p) for la, g in zip(lat_a, gs)]) - off[p] - slack for p in pieces}
        s_b = {p: np.stack([lb @ g.normal(p) for lb, g in zip(lat_b, gs)]) for p in pieces}
        best = {p: np.full(len(encs), np.inf) for p in pieces}
        found = {p: [[] for _ in encs] for p in pieces}  # per encounter: (value, i, j) near its best
        for lo in range(0, n, rows):
            hi = min(lo + rows, n)
            total = j_a[:, lo:hi, None] + j_b[:, None, :]
            for side in pieces:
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
        for k, geo in enumerate(gs):
            bests = {p: float(best[p][k]) for p in pieces if geo.valid[p]}
            picks = {}
            for side in bests:
                cand = [c for c in found[side][k] if c[0] <= _tie_bound(bests[side])]
                ii = np.array([c[1] for c in cand])
                jj = np.array([c[2] for c in cand])
                pick = _pick(np.array([c[0] for c in cand]), _pair_keys(geo, lat_a[k][ii], lat_b[k][jj]))
                picks[side] = (ii[pick], jj[pick])
            side = choose_piece(bests, tie_break, tie_tol)
            i, j = picks[side]
            out.append(Candidate(lat_a[k][i].copy(), lat_b[k][j].copy(), side, FEASIBLE, extras={
                "resolution": resolution, "lattice_points": n, "pairs_evaluated": n * n,
                "piece_costs": bests}))  # fmt: skip
    return out


def dcca(
    encounter: Encounter, geometry: CVO, resolution: int, relative: str, tie_break: str, tie_tol: float
) -> Candidate:
    """Two-stage DCCA search: ``v*`` on the lattice of ``RV_AB``, then ``V_A`` on that of ``RV_A``."""
    lat_rel = polar_lattice(resolution, encounter.v_max_a + encounter.v_max_b)
    j_rel = relative_evaluation(encounter, lat_rel, relative)
    slack = ADMIT_TOL * (encounter.v_max_a + encounter.v_max_b)
    pieces = [p for p in geometry.pieces if p in RELATIVE_PIECES[relative]]
    admissible = {p: lat_rel @ geometry.normal(p) <= geometry.offset(p) + slack for p in pieces}
    best = {p: float(j_rel[admissible[p]].min()) for p in pieces}  # the origin is in every piece
    side = choose_piece(best, tie_break, tie_tol)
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
        FEASIBLE,  # the lattice optimum of each stage; not certified against the exact stages
        extras={
            "resolution": resolution,
            "relative": relative,
            "lattice_points": len(lat_rel),
            "relative_velocity": v_star.tolist(),
            "stage1_value": float(j_rel[idx[order[tried - 1]]]),
            "stage1_candidates_tried": tried,
            "piece_values": best,
        },
    )
