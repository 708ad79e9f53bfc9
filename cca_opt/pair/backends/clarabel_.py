"""``clarabel``: the per-piece convex programs in Clarabel's standard form.

Clarabel solves ``min 1/2 x'Px + q'x  s.t.  Ax + s = b, s in K``. Each program's
``P, q, A, b`` and cones are built directly here from the scaled data of
:mod:`cca_opt.pair.programs` (formulations/fcca_exact.md, scaling.md, dcca_stage1_paper.md,
dcca_stage1_nearest.md, dcca_stage2.md). One solver object per program structure is
built once per thread and re-solved with updated data (presolve and dropping of
structural zeros are off, as Clarabel's data updates require). Tests:
``tests/test_clarabel.py``.
"""

from __future__ import annotations

import time

import numpy as np

from ...exceptions import ProblemError, SolverError
from ...options import Option, boolean, choice, settings_dict
from ...status import FAILED, INACCURATE, OPTIMAL
from ..certificate import RECOVER
from ..evaluation import RELATIVE_EVALUATIONS
from ..programs import QuadraticPair, RelativeProgram, ScaledPair, paper_direction
from . import _pieces

_SETTINGS = {"settings": Option(None, settings_dict, "Clarabel settings overriding the package's",
                                "a dict of clarabel.DefaultSettings fields")}  # fmt: skip
PRUNE_OPTION = {"prune": Option(True, boolean, "skip a piece whose closed-form lower bound shows it cannot win",
                          "True or False")}  # fmt: skip
RELATIVE_OPTION = {"relative": Option("paper", choice(*RELATIVE_EVALUATIONS), "stage-1 relative evaluation",
                                "'paper' or 'nearest'")}  # fmt: skip
#: Options of this backend, per method.
OPTIONS = {"fcca": {**_SETTINGS, **PRUNE_OPTION}, "dcca": {**RELATIVE_OPTION, **_SETTINGS, **PRUNE_OPTION}}
#: A convex program's poor point is a numerical failure: recover it from the exact dual.
CERTIFY = {"fcca": RECOVER, "dcca": RECOVER}

#: Clarabel's statuses in the package's vocabulary; any other status is a failure.
STATUS_MAP = {
    "Solved": OPTIMAL,  # converged to full accuracy
    "AlmostSolved": INACCURATE,  # converged to the reduced tolerances only
}

#: Settings the package sets on top of Clarabel's defaults: tighter tolerances (the
#: programs are tiny, so accuracy is cheap), what data updates need, and no
#: equilibration: an updated solver keeps the scaling computed for the first problem it
#: was built with, which would make every answer depend on the solver's history (the
#: programs are scaled to O(1) by :mod:`cca_opt.pair.programs` instead).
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


def _clarabel():
    import clarabel

    return clarabel


def _csc(dense_pattern: np.ndarray):
    """CSC matrix with a structural entry wherever ``dense_pattern`` is True (values 0)."""
    from scipy import sparse

    rows, cols = np.nonzero(dense_pattern.T)  # column-major order
    rows, cols = cols, rows
    indptr = np.searchsorted(cols, np.arange(dense_pattern.shape[1] + 1))
    return sparse.csc_matrix((np.zeros(len(rows)), rows, indptr), shape=dense_pattern.shape)


def _flat_index(mat) -> np.ndarray:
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
        self._solver = None
        self._key = None

    def solve(self, p_dense, q, a_dense, b, settings: dict, name: str):
        """Solve with the dense data ``P`` (its upper triangle is used), ``q``, ``A``, ``b``.

        Returns ``(x, status, info)``; ``info["duals"]`` holds Clarabel's ``z``.
        """
        from scipy import sparse

        p_vals = p_dense.ravel()[self._p_index]
        a_vals = a_dense.ravel()[self._a_index]
        key = tuple(sorted(settings.items()))
        if self._solver is None or key != self._key:
            self._solver = _clarabel().DefaultSolver(
                sparse.csc_matrix((p_vals, self.P.indices, self.P.indptr), shape=self.P.shape),
                np.asarray(q, float),
                sparse.csc_matrix((a_vals, self.A.indices, self.A.indptr), shape=self.A.shape),
                np.asarray(b, float),
                self.cones,
                solver_settings(settings),
            )
            self._key = key
        else:
            self._solver.update(P=p_vals, q=np.asarray(q, float), A=a_vals, b=np.asarray(b, float))
        start = time.perf_counter()
        try:
            sol = self._solver.solve()
        except (KeyboardInterrupt, SystemExit):
            raise
        except BaseException as exc:  # a panic in the native solver derives from BaseException
            self._solver = None
            raise SolverError(f"Clarabel raised while solving {name}: {exc}", status=FAILED) from exc
        call = time.perf_counter() - start
        raw = str(sol.status)
        info = {"solver_status": raw, "iterations": int(sol.iterations), "time": call}
        status = STATUS_MAP.get(raw)
        if status is None:
            raise SolverError(f"Clarabel failed on {name}: status {raw}", status=FAILED, extras=info)
        info["duals"] = np.array(sol.z, dtype=float)
        return np.array(sol.x, dtype=float), status, info


def solver_settings(overrides: dict):
    """Clarabel's settings: the project's defaults (:data:`SETTINGS`) with ``overrides``; an unknown one named."""
    st = _clarabel().DefaultSettings()
    for name, value in {**SETTINGS, **overrides}.items():
        if not hasattr(st, name):
            allowed = sorted(n for n in dir(st) if not n.startswith("_") and n != "default")
            raise ProblemError(f"unknown Clarabel setting {name!r}; allowed: {', '.join(allowed)}")
        try:
            setattr(st, name, value)
        except (TypeError, ValueError) as exc:
            raise ProblemError(f"Clarabel setting {name!r} rejected {value!r}: {exc}") from exc
    return st


def _soc_rows(offset_cols: int, ncols: int) -> np.ndarray:
    """Pattern of ``s = (t, x)`` rows for the 2-vector at columns ``offset_cols``."""
    pat = np.zeros((3, ncols), dtype=bool)
    pat[1, offset_cols] = pat[2, offset_cols + 1] = True
    return pat


class ClarabelPrograms:
    """The four program structures of ``formulations/``, each built once."""

    def __init__(self):
        cl = _clarabel()
        halfplane_socs = lambda k: [cl.NonnegativeConeT(1)] + [cl.SecondOrderConeT(3)] * k  # noqa: E731
        # FCCA piece: row 0 half-plane on (x_A, x_B), rows 1-3 SOC of x_A, rows 4-6 SOC of x_B
        a = np.vstack([np.ones((1, 4), dtype=bool), _soc_rows(0, 4), _soc_rows(2, 4)])
        self.fcca = _Structure(np.eye(4, dtype=bool), a, halfplane_socs(2))
        # DCCA stage 1: row 0 half-plane on y, rows 1-3 SOC of y; P zero (paper) or diagonal
        a1 = np.vstack([np.ones((1, 2), dtype=bool), _soc_rows(0, 2)])
        self.rel = {
            "paper": _Structure(np.zeros((2, 2), dtype=bool), a1, halfplane_socs(1)),
            "nearest": _Structure(np.eye(2, dtype=bool), a1, halfplane_socs(1)),
        }
        # DCCA stage 2: SOC of y, SOC of y - v*/S
        a2 = np.vstack([_soc_rows(0, 2), _soc_rows(0, 2)])
        self.stage2_structure = _Structure(np.eye(2, dtype=bool), a2, [cl.SecondOrderConeT(3)] * 2)

    def fcca_piece(self, pr: ScaledPair, options: dict):
        """FCCA on one piece, scaled: ``x = (x_A, x_B)``, ``|x_i| <= 1``."""
        p = np.diag([2 * pr.w_a, 2 * pr.w_a, 2 * pr.w_b, 2 * pr.w_b])
        lin = -2.0 * np.concatenate([pr.w_a * pr.t_a, pr.w_b * pr.t_b])
        a = np.zeros((7, 4))
        a[0, :2], a[0, 2:] = pr.s_a * pr.n, -pr.s_b * pr.n
        a[2, 0] = a[3, 1] = a[5, 2] = a[6, 3] = -1.0
        b = np.array([pr.beta, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0])
        x, status, info = self.fcca.solve(p, lin, a, b, options["settings"], "the FCCA piece program")
        info["multiplier"] = float(info.pop("duals")[0])
        return x, status, info

    def relative_piece(self, program: RelativeProgram, options: dict):
        """DCCA stage 1 on one piece, scaled by ``R = Vmax_A + Vmax_B``: returns ``v*``."""
        big = program.radius
        a = np.zeros((4, 2))
        a[0] = program.n
        a[2, 0] = a[3, 1] = -1.0
        b = np.array([program.b / big, 1.0, 0.0, 0.0])
        if program.kind == "paper":
            p, lin = np.zeros((2, 2)), -paper_direction(program)
        else:
            t = program.target / big
            w = 1.0 / max(1.0, float(t @ t))
            p, lin = 2.0 * w * np.eye(2), -2.0 * w * t  # |y - t|^2, scaled
        y, status, info = self.rel[program.kind].solve(
            p, lin, a, b, options["settings"], f"the DCCA stage-1 ({program.kind}) program"
        )
        info.pop("duals")
        return y * big, status, info

    def stage2(self, q: QuadraticPair, v_star: np.ndarray, options: dict):
        """DCCA stage 2, scaled by ``S = Vmax_A + Vmax_B``.

        ``V_A`` with ``|V_A| <= Vmax_A`` and ``|V_A - v*| <= Vmax_B``.
        """
        s = q.v_max_a + q.v_max_b
        m_a, m_b = q.c_a / s, (v_star + q.c_b) / s
        big = max(q.k_a, q.k_b) * max(1.0, float(m_a @ m_a), float(m_b @ m_b))
        ka, kb = q.k_a / big, q.k_b / big
        # k_A |y - m_A|^2 + k_B |y - m_B|^2
        p = 2.0 * (ka + kb) * np.eye(2)
        lin = -2.0 * (ka * m_a + kb * m_b)
        a = np.zeros((6, 2))
        a[1, 0] = a[2, 1] = a[4, 0] = a[5, 1] = -1.0
        b = np.array([q.v_max_a / s, 0.0, 0.0, q.v_max_b / s, -v_star[0] / s, -v_star[1] / s])
        y, status, info = self.stage2_structure.solve(p, lin, a, b, options["settings"], "the DCCA stage-2 program")
        info.pop("duals")
        return y * s, status, info


def programs() -> ClarabelPrograms:
    """This thread's program structures (built on first use)."""
    return _pieces.per_thread("clarabel", ClarabelPrograms)


def solve(method, encounter, geometry, options):
    """Solve ``method`` as the best of its per-piece programs with Clarabel."""
    return _pieces.solve(programs(), method, encounter, geometry, options)


def fleet_program(prog, settings: dict):
    """The fleet's fixed-piece program (``formulations/fleet_fixed_piece.md``) in Clarabel's standard form.

    Built for each fleet's structure (its rows change with the pieces), and re-solved with new data while the
    structure stays (the settings make an updated solver's answer its history's none: :data:`SETTINGS`). Returns
    ``(x, status, info)``, ``x`` of shape (Nc, 2) and ``info["duals"]`` the rows' multipliers.
    """
    from scipy import sparse

    cl = _clarabel()
    nc, rw = prog.size, len(prog.beta)
    diag = np.arange(2 * nc, dtype=np.int32)
    p = sparse.csc_matrix((np.repeat(2.0 * prog.w, 2), diag, np.arange(2 * nc + 1, dtype=np.int32)),
                          shape=(2 * nc, 2 * nc))  # diagonal: its own triu  # fmt: skip
    q = -2.0 * (prog.w[:, None] * prog.t).ravel()
    # the rows, then each robot's cone row block (1, -x_k): rows 3k + 1 and 3k + 2 take -x_k's two entries; in CSC
    # order (column by column, rows ascending), the structural entries the nonzeros
    dense_t = np.zeros((2 * nc, rw + 3 * nc))  # A transposed: its rows A's columns
    if rw:
        dense_t[:, :rw] = prog.matrix().T
    cols = np.arange(2 * nc)
    dense_t[cols, rw + cols + cols // 2 + 1] = -1.0
    col, row = np.nonzero(dense_t)
    a = sparse.csc_matrix((dense_t[col, row], row.astype(np.int32),
                           np.searchsorted(col, np.arange(2 * nc + 1)).astype(np.int32)),
                          shape=(rw + 3 * nc, 2 * nc))  # fmt: skip
    b = np.concatenate([prog.beta, np.tile([1.0, 0.0, 0.0], nc)])
    # the last fleet's solver, re-solved with the new data where the structure is the same (a fleet stepping on)
    last = _pieces.per_thread("clarabel_fleet", dict)
    key = (nc, rw, a.indptr.tobytes(), a.indices.tobytes(), tuple(sorted(settings.items())))
    if last.get("key") == key:
        solver = last["solver"]
        solver.update(P=p.data, q=q, A=a.data, b=b)
    else:
        cones = ([cl.NonnegativeConeT(rw)] if rw else []) + [cl.SecondOrderConeT(3)] * nc
        solver = cl.DefaultSolver(p, q, a, b, cones, solver_settings(settings))
        last.clear()
        last.update(key=key, solver=solver)
    start = time.perf_counter()
    try:
        sol = solver.solve()
    except (KeyboardInterrupt, SystemExit):
        raise
    except BaseException as exc:
        last.clear()
        raise SolverError(f"Clarabel raised on the fleet program: {exc}", status=FAILED) from exc
    call = time.perf_counter() - start
    raw = str(sol.status)
    info = {"solver_status": raw, "iterations": int(sol.iterations), "time": call}
    status = STATUS_MAP.get(raw)
    if status is None:
        status_name = "infeasible" if "Infeasible" in raw else FAILED
        raise SolverError(f"Clarabel failed on the fleet program: status {raw}", status=status_name, extras=info)
    info["duals"] = np.array(sol.z, dtype=float)[:rw]
    return np.array(sol.x, dtype=float).reshape(nc, 2), status, info
