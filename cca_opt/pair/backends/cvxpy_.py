"""``cvxpy``: the per-piece convex programs modelled in CVXPY, the readable reference.

Each program of ``formulations/`` is written once, in its scaled form
(:mod:`cca_opt.pair.programs`), as a DPP-parameterised CVXPY problem (the encounter data
are :class:`cvxpy.Parameter`), compiled on first use and then re-solved with new
parameter values, with Clarabel as the conic solver. Tests: ``tests/test_cvxpy.py``.
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from ...exceptions import ProblemError, SolverError
from ...options import Option, settings_dict
from ...status import FAILED, INACCURATE, OPTIMAL
from ..certificate import RECOVER
from ..programs import QuadraticPair, RelativeProgram, ScaledPair, paper_direction
from . import _pieces
from .clarabel_ import PRUNE_OPTION, RELATIVE_OPTION
from .clarabel_ import SETTINGS as CLARABEL_SETTINGS

_SETTINGS = {"settings": Option(None, settings_dict, "keyword arguments of cvxpy.Problem.solve",
                                "a dict of keyword arguments")}  # fmt: skip
#: Options of this backend, per method.
OPTIONS = {"fcca": {**_SETTINGS, **PRUNE_OPTION}, "dcca": {**RELATIVE_OPTION, **_SETTINGS, **PRUNE_OPTION}}
#: A convex program's poor point is a numerical failure: recover it from the exact dual.
CERTIFY = {"fcca": RECOVER, "dcca": RECOVER}

#: CVXPY's statuses in the package's vocabulary; any other status is a failure.
STATUS_MAP = {
    "optimal": OPTIMAL,  # cvxpy.OPTIMAL: solved to the solver's full accuracy
    "optimal_inaccurate": INACCURATE,  # cvxpy.OPTIMAL_INACCURATE: solved to reduced accuracy
}

#: Keyword arguments of ``Problem.solve``: Clarabel with the ``clarabel`` backend's
#: settings. CVXPY keeps the Clarabel solver between solves and updates its data, so the
#: same reasons hold: no presolve, no dropped zeros, and no equilibration, whose
#: scaling an updated solver would carry over from its first problem.
SOLVE_KWARGS = {"solver": "CLARABEL", **{k: v for k, v in CLARABEL_SETTINGS.items() if k != "verbose"}}


class _Problem:
    def __init__(self, problem, params: dict, variables: dict, name: str, halfplane=None):
        if not problem.is_dcp(dpp=True):  # pragma: no cover - a modelling error of this module
            raise RuntimeError(f"{name} is not DPP")
        self.problem, self.params, self.variables, self.name = problem, params, variables, name
        self.halfplane = halfplane  # the constraint whose multiplier the certificate uses
        self.solver_settings = None  # the user settings of the previous solve

    def solve(self, values: dict, kwargs: dict):
        import cvxpy as cp

        for key, value in values.items():
            self.params[key].value = value
        try:
            with warnings.catch_warnings():
                # an inaccurate solve is reported through the status, not a warning
                warnings.filterwarnings("ignore", message="Solution may be inaccurate")
                # CVXPY reuses its cached Clarabel solver and keeps that solver's old settings
                # where none are passed: settings that changed since the last solve need a fresh one
                fresh = kwargs != self.solver_settings
                self.solver_settings = dict(kwargs)
                start = time.perf_counter()
                self.problem.solve(**{**SOLVE_KWARGS, "warm_start": not fresh, **kwargs})
                call = time.perf_counter() - start
        except cp.error.SolverError as exc:
            raise SolverError(f"CVXPY/Clarabel failed on {self.name}: {exc}", status=FAILED) from exc
        except (TypeError, ValueError) as exc:
            raise ProblemError(f"settings {kwargs!r} rejected by cvxpy.Problem.solve: {exc}") from exc
        raw = self.problem.status
        stats = self.problem.solver_stats
        info = {
            "solver_status": raw,
            "iterations": stats.num_iters,
            "time": call,  # the whole Problem.solve, as the other backends time their calls
            "compile_time": self.problem.compilation_time,
        }
        status = STATUS_MAP.get(raw)
        if status is None:
            raise SolverError(f"CVXPY/Clarabel failed on {self.name}: status {raw}", status=FAILED, extras=info)
        x = np.concatenate([np.asarray(v.value, dtype=float).ravel() for v in self.variables.values()])
        if self.halfplane is not None:
            info["multiplier"] = float(np.asarray(self.halfplane.dual_value, dtype=float).ravel()[0])
        return x, status, info


def _fcca_piece() -> _Problem:
    import cvxpy as cp

    x_a, x_b = cp.Variable(2, name="x_A"), cp.Variable(2, name="x_B")
    # w_i |x_i - t_i|^2 as |r_i x_i - r_i t_i|^2 with r_i = sqrt(w_i): DPP
    r_a, r_b = cp.Parameter(nonneg=True, name="r_a"), cp.Parameter(nonneg=True, name="r_b")
    u_a, u_b = cp.Parameter(2, name="u_a"), cp.Parameter(2, name="u_b")  # r_i t_i
    m_a, m_b = cp.Parameter(2, name="m_a"), cp.Parameter(2, name="m_b")  # s_A n, s_B n
    beta = cp.Parameter(name="beta")
    objective = cp.Minimize(cp.sum_squares(r_a * x_a - u_a) + cp.sum_squares(r_b * x_b - u_b))
    halfplane = m_a @ x_a - m_b @ x_b <= beta
    constraints = [cp.norm(x_a, 2) <= 1, cp.norm(x_b, 2) <= 1, halfplane]
    params = {"r_a": r_a, "r_b": r_b, "u_a": u_a, "u_b": u_b, "m_a": m_a, "m_b": m_b, "beta": beta}
    return _Problem(cp.Problem(objective, constraints), params, {"x_A": x_a, "x_B": x_b},
                    "the FCCA piece program", halfplane)  # fmt: skip


def _relative(kind: str) -> _Problem:
    import cvxpy as cp

    y = cp.Variable(2, name="y")
    n, beta = cp.Parameter(2, name="n"), cp.Parameter(name="beta")
    target = cp.Parameter(2, name="target")  # e(psi) for paper, the scaled c*_A - c*_B for nearest
    weight = cp.Parameter(nonneg=True, name="weight")
    if kind == "paper":
        objective = cp.Minimize(-(target @ y))
    else:
        objective = cp.Minimize(cp.sum_squares(weight * y - target))
    constraints = [cp.norm(y, 2) <= 1, n @ y <= beta]
    params = {"n": n, "beta": beta, "target": target}
    if kind == "nearest":
        params["weight"] = weight
    return _Problem(cp.Problem(objective, constraints), params, {"y": y}, f"the DCCA stage-1 ({kind}) program")


def _stage2() -> _Problem:
    import cvxpy as cp

    y = cp.Variable(2, name="y")
    s_a, s_b = cp.Parameter(nonneg=True, name="s_a"), cp.Parameter(nonneg=True, name="s_b")
    t_a, t_b = cp.Parameter(2, name="t_a"), cp.Parameter(2, name="t_b")
    r_a, r_b = cp.Parameter(nonneg=True, name="r_a"), cp.Parameter(nonneg=True, name="r_b")
    v_star = cp.Parameter(2, name="v_star")
    objective = cp.Minimize(cp.sum_squares(s_a * y - t_a) + cp.sum_squares(s_b * y - t_b))
    constraints = [cp.norm(y, 2) <= r_a, cp.norm(y - v_star, 2) <= r_b]
    params = {"s_a": s_a, "s_b": s_b, "t_a": t_a, "t_b": t_b, "r_a": r_a, "r_b": r_b, "v_star": v_star}
    return _Problem(cp.Problem(objective, constraints), params, {"y": y}, "the DCCA stage-2 program")


class CvxpyPrograms:
    """The four programs of ``formulations/``, each compiled on first use."""

    def __init__(self):
        self._built: dict[str, _Problem] = {}

    def _get(self, name: str) -> _Problem:
        prob = self._built.get(name)
        if prob is None:
            prob = self._built[name] = {
                "fcca": _fcca_piece,
                "stage2": _stage2,
                "paper": lambda: _relative("paper"),
                "nearest": lambda: _relative("nearest"),
            }[name]()
        return prob

    def fcca_piece(self, pr: ScaledPair, options: dict):
        """FCCA on one piece, scaled: ``x = (x_A, x_B)``."""
        r_a, r_b = np.sqrt(pr.w_a), np.sqrt(pr.w_b)
        values = {"r_a": r_a, "r_b": r_b, "u_a": r_a * pr.t_a, "u_b": r_b * pr.t_b,
                  "m_a": pr.s_a * pr.n, "m_b": pr.s_b * pr.n, "beta": pr.beta}  # fmt: skip
        return self._get("fcca").solve(values, options["settings"])

    def relative_piece(self, program: RelativeProgram, options: dict):
        """DCCA stage 1 on one piece, scaled by ``R = Vmax_A + Vmax_B``: ``v*``."""
        big = program.radius
        values = {"n": program.n, "beta": program.b / big}
        if program.kind == "paper":
            values["target"] = paper_direction(program)
        else:
            t = program.target / big
            w = 1.0 / max(1.0, float(np.sqrt(t @ t)))
            values.update(target=w * t, weight=w)
        y, status, info = self._get(program.kind).solve(values, options["settings"])
        return y * big, status, info

    def stage2(self, q: QuadraticPair, v_star: np.ndarray, options: dict):
        """DCCA stage 2, scaled by ``S = Vmax_A + Vmax_B``."""
        s = q.v_max_a + q.v_max_b
        m_a, m_b = q.c_a / s, (v_star + q.c_b) / s
        big = max(q.k_a, q.k_b) * max(1.0, float(m_a @ m_a), float(m_b @ m_b))
        s_a, s_b = np.sqrt(q.k_a / big), np.sqrt(q.k_b / big)
        values = {"s_a": s_a, "s_b": s_b, "t_a": s_a * m_a, "t_b": s_b * m_b, "r_a": q.v_max_a / s,
                  "r_b": q.v_max_b / s, "v_star": v_star / s}  # fmt: skip
        y, status, info = self._get("stage2").solve(values, options["settings"])
        return y * s, status, info


def programs() -> CvxpyPrograms:
    """This thread's compiled problems (built on first use)."""
    return _pieces.per_thread("cvxpy", CvxpyPrograms)


def solve(method, encounter, geometry, options):
    """Solve ``method`` as the best of its per-piece programs with CVXPY."""
    return _pieces.solve(programs(), method, encounter, geometry, options)


def fleet_program(prog, settings: dict):
    """The fleet's fixed-piece program written in CVXPY (the readable reference), solved by Clarabel.

    Returns ``(x, status, info)`` as :func:`cca_opt.pair.backends.clarabel_.fleet_program`.
    """
    import cvxpy as cp

    nc = prog.size
    x = cp.Variable((nc, 2), name="x")
    objective = cp.Minimize(cp.sum([prog.w[i] * cp.sum_squares(x[i] - prog.t[i]) for i in range(nc)]))
    constraints = [cp.norm(x[i], 2) <= 1 for i in range(nc)]
    rows = None
    if len(prog.beta):
        a = prog.matrix()
        rows = a @ cp.reshape(x, (2 * nc,), order="C") <= prog.beta
        constraints.append(rows)
    problem = cp.Problem(objective, constraints)
    start = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="Solution may be inaccurate")
            problem.solve(**{**SOLVE_KWARGS, **settings})
    except cp.error.SolverError as exc:
        raise SolverError(f"CVXPY/Clarabel failed on the fleet program: {exc}", status=FAILED) from exc
    except (TypeError, ValueError) as exc:
        raise ProblemError(f"settings {settings!r} rejected by cvxpy.Problem.solve: {exc}") from exc
    info = {"solver_status": problem.status, "iterations": problem.solver_stats.num_iters,
            "time": time.perf_counter() - start, "compile_time": problem.compilation_time}  # fmt: skip
    status = STATUS_MAP.get(problem.status)
    if status is None:
        name = "infeasible" if "infeasible" in str(problem.status) else FAILED
        raise SolverError(f"CVXPY/Clarabel failed on the fleet program: status {problem.status}", status=name,
                          extras=info)  # fmt: skip
    info["duals"] = np.asarray(rows.dual_value, dtype=float).ravel() if rows is not None else np.zeros(0)
    return np.asarray(x.value, dtype=float), status, info
