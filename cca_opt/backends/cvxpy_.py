"""``cvxpy``: the per-half-plane convex programs modelled in CVXPY, the readable reference.

Each program of ``formulations/`` is written once as a DPP-parameterised CVXPY
problem (the encounter data are :class:`cvxpy.Parameter`), compiled on first use
and then re-solved with new parameter values, with Clarabel as the conic solver.
Tests: ``tests/test_cvxpy.py``.
"""

from __future__ import annotations

import threading
import time
import warnings

import cvxpy as cp
import numpy as np

from ..exceptions import ProblemError, SolverError
from ..programs import QuadraticPair, RelativeProgram, paper_direction
from ..solution import INACCURATE, OPTIMAL
from . import _halfplanes
from .clarabel_ import SETTINGS as CLARABEL_SETTINGS

#: CVXPY's statuses in the package's vocabulary; any other status is a failure.
STATUS_MAP = {
    cp.OPTIMAL: OPTIMAL,  # solved to the solver's full accuracy
    cp.OPTIMAL_INACCURATE: INACCURATE,  # solved to reduced accuracy
}

#: Keyword arguments of ``Problem.solve``: Clarabel with the ``clarabel`` backend's
#: settings. CVXPY keeps the Clarabel solver between solves and updates its data, so the
#: same reasons hold: no presolve, no dropped zeros, and no equilibration, whose
#: scaling an updated solver would carry over from its first problem.
SOLVE_KWARGS = {"solver": cp.CLARABEL, **{k: v for k, v in CLARABEL_SETTINGS.items() if k != "verbose"}}


class _Problem:
    def __init__(self, problem: cp.Problem, params: dict, variables: dict, name: str):
        assert problem.is_dcp(dpp=True), name
        self.problem, self.params, self.variables, self.name = problem, params, variables, name
        self._settings = None  # the user settings of the previous solve

    def solve(self, values: dict, kwargs: dict):
        for key, value in values.items():
            self.params[key].value = value
        try:
            with warnings.catch_warnings():
                # an inaccurate solve is reported through the status, not a warning
                warnings.filterwarnings("ignore", message="Solution may be inaccurate")
                # CVXPY reuses its cached Clarabel solver and keeps that solver's old settings
                # where none are passed: settings that changed since the last solve need a fresh one
                fresh = kwargs != self._settings
                self._settings = dict(kwargs)
                start = time.perf_counter()
                self.problem.solve(**{**SOLVE_KWARGS, "warm_start": not fresh, **kwargs})
                call = time.perf_counter() - start
        except cp.error.SolverError as exc:
            raise SolverError(f"CVXPY/Clarabel failed on {self.name}: {exc}") from exc
        except (TypeError, ValueError) as exc:
            raise ProblemError(f"settings {kwargs!r} rejected by cvxpy.Problem.solve: {exc}") from exc
        raw = self.problem.status
        stats = self.problem.solver_stats
        info = {
            "solver_status": raw,
            "iterations": stats.num_iters,
            "call_time": call,  # the whole Problem.solve
            "solver_time": stats.solve_time,  # Clarabel's own timer
            "compile_time": self.problem.compilation_time,
        }
        status = STATUS_MAP.get(raw)
        if status is None:
            raise SolverError(f"CVXPY/Clarabel failed on {self.name}: status {raw}", status=raw, extras=info)
        x = np.concatenate([np.asarray(v.value, dtype=float).ravel() for v in self.variables.values()])
        return x, status, info


def _fcca_side() -> _Problem:
    v_a, v_b = cp.Variable(2, name="V_A"), cp.Variable(2, name="V_B")
    # k_i |V_i - c_i|^2 as |s_i V_i - s_i c_i|^2 with s_i = sqrt(k_i): DPP
    s_a, s_b = cp.Parameter(nonneg=True, name="s_a"), cp.Parameter(nonneg=True, name="s_b")
    t_a, t_b = cp.Parameter(2, name="t_a"), cp.Parameter(2, name="t_b")
    r_a, r_b = cp.Parameter(nonneg=True, name="r_a"), cp.Parameter(nonneg=True, name="r_b")
    n = cp.Parameter(2, name="n")
    objective = cp.Minimize(cp.sum_squares(s_a * v_a - t_a) + cp.sum_squares(s_b * v_b - t_b))
    constraints = [cp.norm(v_a, 2) <= r_a, cp.norm(v_b, 2) <= r_b, n @ (v_a - v_b) <= 0]
    params = {"s_a": s_a, "s_b": s_b, "t_a": t_a, "t_b": t_b, "r_a": r_a, "r_b": r_b, "n": n}
    return _Problem(
        cp.Problem(objective, constraints), params, {"V_A": v_a, "V_B": v_b}, "the FCCA half-plane program"
    )


def _relative(kind: str) -> _Problem:
    v = cp.Variable(2, name="v")
    radius, n = cp.Parameter(nonneg=True, name="radius"), cp.Parameter(2, name="n")
    target = cp.Parameter(2, name="target")  # e(psi) for paper, c*_A - c*_B for nearest
    if kind == "paper":
        objective = cp.Minimize(-(target @ v))
    else:
        objective = cp.Minimize(cp.sum_squares(v - target))
    constraints = [cp.norm(v, 2) <= radius, n @ v <= 0]
    return _Problem(
        cp.Problem(objective, constraints),
        {"radius": radius, "n": n, "target": target},
        {"v": v},
        f"the DCCA stage-1 ({kind}) program",
    )


def _stage2() -> _Problem:
    v_a = cp.Variable(2, name="V_A")
    s_a, s_b = cp.Parameter(nonneg=True, name="s_a"), cp.Parameter(nonneg=True, name="s_b")
    t_a, t_b = cp.Parameter(2, name="t_a"), cp.Parameter(2, name="t_b")
    r_a, r_b = cp.Parameter(nonneg=True, name="r_a"), cp.Parameter(nonneg=True, name="r_b")
    v_star = cp.Parameter(2, name="v_star")
    objective = cp.Minimize(cp.sum_squares(s_a * v_a - t_a) + cp.sum_squares(s_b * v_a - t_b))
    constraints = [cp.norm(v_a, 2) <= r_a, cp.norm(v_a - v_star, 2) <= r_b]
    params = {"s_a": s_a, "s_b": s_b, "t_a": t_a, "t_b": t_b, "r_a": r_a, "r_b": r_b, "v_star": v_star}
    return _Problem(cp.Problem(objective, constraints), params, {"V_A": v_a}, "the DCCA stage-2 program")


def _scaled(q: QuadraticPair):
    scale = 1.0 / max(q.k_a, q.k_b)
    return np.sqrt(q.k_a * scale), np.sqrt(q.k_b * scale)


class CvxpyPrograms:
    """The four programs of ``formulations/``, each compiled on first use."""

    def __init__(self):
        self._built: dict[str, _Problem] = {}

    def _get(self, name: str) -> _Problem:
        prob = self._built.get(name)
        if prob is None:
            prob = self._built[name] = {
                "fcca": _fcca_side,
                "stage2": _stage2,
                "paper": lambda: _relative("paper"),
                "nearest": lambda: _relative("nearest"),
            }[name]()
        return prob

    def fcca_side(self, q: QuadraticPair, n: np.ndarray, options: dict):
        """FCCA on the half-plane ``n . (V_A - V_B) <= 0``: ``x = (V_A, V_B)``."""
        s_a, s_b = _scaled(q)
        return self._get("fcca").solve(
            {
                "s_a": s_a,
                "s_b": s_b,
                "t_a": s_a * q.c_a,
                "t_b": s_b * q.c_b,
                "r_a": q.v_max_a,
                "r_b": q.v_max_b,
                "n": n,
            },
            options["settings"],
        )

    def relative_side(self, program: RelativeProgram, options: dict):
        """DCCA stage 1 on one half-plane: ``v*``."""
        target = paper_direction(program) if program.kind == "paper" else program.target
        return self._get(program.kind).solve(
            {"radius": program.radius, "n": program.n, "target": target}, options["settings"]
        )

    def stage2(self, q: QuadraticPair, v_star: np.ndarray, options: dict):
        """DCCA stage 2: ``V_A`` with ``|V_A| <= Vmax_A``, ``|V_A - v*| <= Vmax_B``."""
        s_a, s_b = _scaled(q)
        return self._get("stage2").solve(
            {
                "s_a": s_a,
                "s_b": s_b,
                "t_a": s_a * q.c_a,
                "t_b": s_b * (v_star + q.c_b),
                "r_a": q.v_max_a,
                "r_b": q.v_max_b,
                "v_star": v_star,
            },
            options["settings"],
        )


_local = threading.local()


def programs() -> CvxpyPrograms:
    """This thread's compiled problems (built on first use)."""
    progs = getattr(_local, "programs", None)
    if progs is None:
        progs = _local.programs = CvxpyPrograms()
    return progs


def solve(method, encounter, geometry, options):
    """Solve ``method`` as the better of its two half-plane programs with CVXPY."""
    return _halfplanes.solve(programs(), method, encounter, geometry, options)
