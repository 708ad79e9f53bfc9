"""``clarabel``: the per-half-plane convex programs in Clarabel's standard form.

Clarabel solves ``min 1/2 x'Px + q'x  s.t.  Ax + s = b, s in K``. Each program's
``P, q, A, b`` and cones are built directly here (formulations/fcca_exact.md,
dcca_stage1_paper.md, dcca_stage1_nearest.md, dcca_stage2.md). One solver object
per program structure is built once per thread and re-solved with updated data
(presolve and dropping of structural zeros are off, as Clarabel's data updates
require). Tests: ``tests/test_clarabel.py``.
"""

from __future__ import annotations

import threading
import time

import clarabel
import numpy as np
from scipy import sparse

from ..exceptions import ProblemError, SolverError
from ..programs import QuadraticPair, RelativeProgram, paper_direction
from ..solution import INACCURATE, OPTIMAL
from . import _halfplanes

#: Clarabel's statuses in the package's vocabulary; any other status is a failure.
STATUS_MAP = {
    "Solved": OPTIMAL,  # converged to full accuracy
    "AlmostSolved": INACCURATE,  # converged to the reduced tolerances only
}

#: Settings the package sets on top of Clarabel's defaults: tighter tolerances (the
#: programs are tiny, so accuracy is cheap), what data updates need, and no
#: equilibration: an updated solver keeps the scaling computed for the first problem it
#: was built with, which would make every answer depend on the solver's history (the
#: programs are already scaled to O(1) here).
SETTINGS = {
    "verbose": False,
    "presolve_enable": False,
    "input_sparse_dropzeros": False,
    "equilibrate_enable": False,
    "tol_gap_abs": 1e-10,
    "tol_gap_rel": 1e-10,
    "tol_feas": 1e-10,
    "tol_ktratio": 1e-8,
}


def _csc(dense_pattern: np.ndarray) -> sparse.csc_matrix:
    """CSC matrix with a structural entry wherever ``dense_pattern`` is True (values 0)."""
    rows, cols = np.nonzero(dense_pattern.T)  # column-major order
    rows, cols = cols, rows
    indptr = np.searchsorted(cols, np.arange(dense_pattern.shape[1] + 1))
    return sparse.csc_matrix((np.zeros(len(rows)), rows, indptr), shape=dense_pattern.shape)


def _flat_index(mat: sparse.csc_matrix) -> np.ndarray:
    """Positions in a row-major dense array of ``mat``'s structural entries, in CSC order."""
    cols = np.repeat(np.arange(mat.shape[1]), np.diff(mat.indptr))
    return mat.indices * mat.shape[1] + cols


class _Structure:
    """One program structure (sparsity pattern and cones), solved repeatedly."""

    def __init__(self, p_pattern, a_pattern, cones):
        self.P = _csc(np.triu(p_pattern))
        self.A = _csc(a_pattern)
        self._p_index, self._a_index = _flat_index(self.P), _flat_index(self.A)
        self.cones = cones
        self.n = a_pattern.shape[1]
        self._solver = None
        self._key = None

    def solve(self, p_dense, q, a_dense, b, settings: dict, name: str):
        """Solve with the dense data ``P`` (its upper triangle is used), ``q``, ``A``, ``b``."""
        p_vals = p_dense.ravel()[self._p_index]
        a_vals = a_dense.ravel()[self._a_index]
        key = tuple(sorted(settings.items()))
        if self._solver is None or key != self._key:
            self._solver = clarabel.DefaultSolver(
                sparse.csc_matrix((p_vals, self.P.indices, self.P.indptr), shape=self.P.shape),
                np.asarray(q, float),
                sparse.csc_matrix((a_vals, self.A.indices, self.A.indptr), shape=self.A.shape),
                np.asarray(b, float),
                self.cones,
                _settings(settings),
            )
            self._key = key
        else:
            self._solver.update(P=p_vals, q=np.asarray(q, float), A=a_vals, b=np.asarray(b, float))
        try:
            start = time.perf_counter()
            sol = self._solver.solve()
            call = time.perf_counter() - start
        except (KeyboardInterrupt, SystemExit):
            raise
        except BaseException as exc:  # a panic in the native solver derives from BaseException
            self._solver = None
            raise SolverError(f"Clarabel raised while solving {name}: {exc}") from exc
        raw = str(sol.status)
        info = {"solver_status": raw, "iterations": int(sol.iterations), "solver_time": call,
                "clarabel_time": float(sol.solve_time)}  # fmt: skip
        status = STATUS_MAP.get(raw)
        if status is None:
            raise SolverError(f"Clarabel failed on {name}: status {raw}", status=raw, extras=info)
        return np.array(sol.x, dtype=float), status, info


def _settings(overrides: dict) -> clarabel.DefaultSettings:
    st = clarabel.DefaultSettings()
    for name, value in {**SETTINGS, **overrides}.items():
        if not hasattr(st, name):
            allowed = sorted(n for n in dir(st) if not n.startswith("_") and n != "default")
            raise ProblemError(f"unknown Clarabel setting {name!r}; allowed: {', '.join(allowed)}")
        setattr(st, name, value)
    return st


def _soc_rows(offset_cols: int, ncols: int) -> np.ndarray:
    """Pattern of ``s = (t, V)`` rows for the 2-vector at columns ``offset_cols``."""
    pat = np.zeros((3, ncols), dtype=bool)
    pat[1, offset_cols] = pat[2, offset_cols + 1] = True
    return pat


def _cones_halfplane_socs(count: int):
    return [clarabel.NonnegativeConeT(1)] + [clarabel.SecondOrderConeT(3)] * count


class ClarabelPrograms:
    """The four program structures of ``formulations/``, each built once."""

    def __init__(self):
        full = np.ones((4, 4), dtype=bool) & np.eye(4, dtype=bool)
        # FCCA side: row 0 half-plane on (V_A, V_B), rows 1-3 SOC of V_A, rows 4-6 SOC of V_B
        a = np.vstack([np.ones((1, 4), dtype=bool), _soc_rows(0, 4), _soc_rows(2, 4)])
        self.fcca = _Structure(full, a, _cones_halfplane_socs(2))
        # DCCA stage 1: row 0 half-plane on v, rows 1-3 SOC of v; P zero (paper) or diagonal
        a1 = np.vstack([np.ones((1, 2), dtype=bool), _soc_rows(0, 2)])
        self.rel = {
            "paper": _Structure(np.zeros((2, 2), dtype=bool), a1, _cones_halfplane_socs(1)),
            "nearest": _Structure(np.eye(2, dtype=bool), a1, _cones_halfplane_socs(1)),
        }
        # DCCA stage 2: SOC of V_A, SOC of V_A - v*
        a2 = np.vstack([_soc_rows(0, 2), _soc_rows(0, 2)])
        self.stage2_structure = _Structure(np.eye(2, dtype=bool), a2, [clarabel.SecondOrderConeT(3)] * 2)

    def fcca_side(self, q: QuadraticPair, n: np.ndarray, options: dict):
        """FCCA on the half-plane ``n . (V_A - V_B) <= 0``: ``x = (V_A, V_B)``."""
        scale = 1.0 / max(q.k_a, q.k_b)  # objective normalised to O(1) curvature
        ka, kb = q.k_a * scale, q.k_b * scale
        p = np.diag([2 * ka, 2 * ka, 2 * kb, 2 * kb])
        lin = -2.0 * np.concatenate([ka * q.c_a, kb * q.c_b])
        a = np.zeros((7, 4))
        a[0, :2], a[0, 2:] = n, -n
        a[1 + 1, 0] = a[1 + 2, 1] = -1.0
        a[4 + 1, 2] = a[4 + 2, 3] = -1.0
        b = np.array([0.0, q.v_max_a, 0.0, 0.0, q.v_max_b, 0.0, 0.0])
        return self.fcca.solve(p, lin, a, b, options["settings"], "the FCCA half-plane program")

    def relative_side(self, program: RelativeProgram, options: dict):
        """DCCA stage 1 on one half-plane: ``v*``."""
        a = np.zeros((4, 2))
        a[0] = program.n
        a[2, 0] = a[3, 1] = -1.0
        b = np.array([0.0, program.radius, 0.0, 0.0])
        if program.kind == "paper":
            p, lin = np.zeros((2, 2)), -paper_direction(program)
        else:
            p, lin = 2.0 * np.eye(2), -2.0 * program.target  # |v - t|^2, scale dropped
        return self.rel[program.kind].solve(
            p, lin, a, b, options["settings"], f"the DCCA stage-1 ({program.kind}) program"
        )

    def stage2(self, q: QuadraticPair, v_star: np.ndarray, options: dict):
        """DCCA stage 2: ``V_A`` with ``|V_A| <= Vmax_A``, ``|V_A - v*| <= Vmax_B``."""
        scale = 1.0 / max(q.k_a, q.k_b)
        ka, kb = q.k_a * scale, q.k_b * scale
        # k_A |V_A - c_A|^2 + k_B |V_A - (v* + c_B)|^2
        p = 2.0 * (ka + kb) * np.eye(2)
        lin = -2.0 * (ka * q.c_a + kb * (v_star + q.c_b))
        a = np.zeros((6, 2))
        a[1, 0] = a[2, 1] = a[4, 0] = a[5, 1] = -1.0
        b = np.array([q.v_max_a, 0.0, 0.0, q.v_max_b, -v_star[0], -v_star[1]])
        return self.stage2_structure.solve(p, lin, a, b, options["settings"], "the DCCA stage-2 program")


_local = threading.local()


def programs() -> ClarabelPrograms:
    """This thread's program structures (built on first use)."""
    progs = getattr(_local, "programs", None)
    if progs is None:
        progs = _local.programs = ClarabelPrograms()
    return progs


def solve(method, encounter, geometry, options):
    """Solve ``method`` as the better of its two half-plane programs with Clarabel."""
    return _halfplanes.solve(programs(), method, encounter, geometry, options)
