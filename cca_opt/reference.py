"""Independent exact solutions of the per-half-plane programs, to machine precision.

These are the exact references the backends are tested and validated against.
They use no optimisation solver, only the structure of each program:

- FCCA on a half-plane ``n . (V_A - V_B) <= 0``: for a multiplier ``lam >= 0`` of the
  half-plane the Lagrangian separates into two projections onto the speed disks,
  ``V_A(lam) = proj_A(c_A - lam n / (2 k_A))`` and ``V_B(lam) = proj_B(c_B + lam n / (2 k_B))``;
  ``g(lam) = n . (V_A(lam) - V_B(lam))`` is continuous and non-increasing, so the
  optimum is ``lam = 0`` if ``g(0) <= 0`` and otherwise the root of ``g``, found by
  bisection (strong duality holds: the program is convex and the only non-linear
  constraints, the disks, have interior points).
- DCCA stage 1, ``nearest``: the projection of ``c*_A - c*_B`` onto a disk cut by a
  half-plane, in closed form; ``paper``: ``(Vmax_A + Vmax_B) e(psi)``.
- DCCA stage 2: the projection of the weighted mean of the two centres onto the
  lens of two disks, in closed form.
"""

from __future__ import annotations

import numpy as np

from .encounter import Encounter
from .evaluation import cost, own_optima
from .geometry import SIDES, choose_side, cvo, project_disk
from .programs import quadratic_pair, relative_program
from .solution import Solution


def fcca_side(q, n: np.ndarray, iterations: int = 200) -> tuple[np.ndarray, np.ndarray]:
    """Exact optimum of the FCCA program on the half-plane with normal ``n``."""

    def pair(lam):
        return (
            project_disk(q.c_a - lam * n / (2 * q.k_a), q.v_max_a),
            project_disk(q.c_b + lam * n / (2 * q.k_b), q.v_max_b),
        )

    def g(lam):
        a, b = pair(lam)
        return float(n @ (a - b))

    if g(0.0) <= 0.0:
        return pair(0.0)
    lo, hi = 0.0, 1.0
    while g(hi) > 0.0:
        lo, hi = hi, 2.0 * hi
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        if g(mid) > 0.0:
            lo = mid
        else:
            hi = mid
    a, b = pair(hi)  # g(hi) <= 0: feasible
    return a, b


def project_disk_halfplane(t: np.ndarray, radius: float, n: np.ndarray) -> np.ndarray:
    """Euclidean projection of ``t`` onto ``{ |v| <= radius, n . v <= 0 }`` (``|n| = 1``)."""
    if n @ t <= 0.0:
        return project_disk(t, radius)
    on_line = t - (n @ t) * n
    norm = float(np.hypot(*on_line))
    if norm <= radius:
        return on_line
    return on_line * (radius / norm)


def project_lens(m: np.ndarray, r1: float, centre2: np.ndarray, r2: float) -> np.ndarray:
    """Euclidean projection of ``m`` onto ``{ |V| <= r1 } cap { |V - centre2| <= r2 }`` (non-empty)."""

    def inside(v, eps=1e-14):
        return np.hypot(*v) <= r1 * (1 + eps) and np.hypot(*(v - centre2)) <= r2 * (1 + eps)

    if inside(m):
        return m.copy()
    p1 = project_disk(m, r1)
    if inside(p1):
        return p1
    p2 = centre2 + project_disk(m - centre2, r2)
    if inside(p2):
        return p2
    d = float(np.hypot(*centre2))
    if d == 0.0:
        return project_disk(m, min(r1, r2))
    # the corners of the lens: the intersections of the two circles
    x = (d * d + r1 * r1 - r2 * r2) / (2 * d)
    h = np.sqrt(max(r1 * r1 - x * x, 0.0))
    u = centre2 / d
    w = np.array([-u[1], u[0]])
    corners = [x * u + h * w, x * u - h * w]
    return min(corners, key=lambda c: float(np.sum((c - m) ** 2)))


def stage2(q, v_star: np.ndarray) -> np.ndarray:
    """Exact DCCA stage-2 ``V_A`` for relative velocity ``v_star``."""
    m = (q.k_a * q.c_a + q.k_b * (v_star + q.c_b)) / (q.k_a + q.k_b)
    return project_lens(m, q.v_max_a, v_star, q.v_max_b)


def relative_side(program) -> np.ndarray:
    """Exact DCCA stage-1 ``v*`` of one side."""
    if program.kind == "paper":
        return program.radius * np.array([np.cos(program.psi), np.sin(program.psi)])
    return project_disk_halfplane(program.target, program.radius, program.n)


def solve(
    encounter: Encounter,
    method: str = "fcca",
    relative: str = "paper",
    tie_break: str = "right",
    tie_tol: float = 1e-7,
) -> Solution:
    """Exact answer of ``method`` ("fcca" or "dcca") for ``encounter``, without a solver."""
    geo = cvo(encounter)
    a, b = own_optima(encounter)
    q = quadratic_pair(encounter)
    side = None
    if geo.contains(a - b):
        if method == "fcca":
            per = {s: fcca_side(q, geo.normal(s)) for s in SIDES}
            side = choose_side({s: float(cost(encounter, *p)) for s, p in per.items()}, tie_break, tie_tol)
            a, b = per[side]
        else:
            progs = {s: relative_program(encounter, geo, s, relative) for s in SIDES}
            per = {s: relative_side(p) for s, p in progs.items()}
            vals = {s: progs[s].value(v) for s, v in per.items()}
            side = choose_side(vals, tie_break, tie_tol)
            a = stage2(q, per[side])
            b = a - per[side]
    return Solution(
        a, b, float(cost(encounter, a, b)), side, "optimal", method, "reference", overlap=geo.overlap
    )
