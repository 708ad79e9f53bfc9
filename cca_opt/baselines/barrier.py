"""Safety barrier certificates (Wang, Ames & Egerstedt 2017), as the Robotarium applies them, with Clarabel.

One centralised QP per step (``formulations/barrier.md``):

    minimise    sum_i |u_i - u_hat_i|^2
    subject to  -2 dx_ij . (u_i - u_j) <= gamma h_ij^p,   h_ij = |dx_ij|^2 - d_s^2,   every pair i < j,
                |u_i| <= Vmax_i,

with ``dx_ij = x_i - x_j``, ``u_hat`` each robot's preferred velocity (clipped to its speed
limit, as the Robotarium clips it to its magnitude limit), ``d_s`` the safety distance
(default the pair's combined radius) and ``gamma`` the barrier gain. Two forms:

- ``"discrete"`` (the default, scale-consistent): ``p = 1`` and ``gamma = 1 / dt``, the exact
  discrete-time barrier: ``|dx + du t|^2 >= |dx|^2 + 2 t dx . du >= d_s^2`` for ``t in [0, dt]``,
  so no pair overlaps over a step whatever the units;
- ``"robotarium"``: ``p = 3`` and the Robotarium's ``gamma = 100``, tuned for its 0.17 m robots
  (at other scales it binds only near contact).

The Robotarium library has no speed limits inside the QP; here they are second-order cones, and
if they leave no feasible point the QP is solved without them and its answer clipped (counted
in ``relaxed``). No dependency on the Robotarium package.
"""

from __future__ import annotations

import time

import numpy as np

from ..exceptions import SolverError
from ..options import Option, check_all, choice, positive_or_none
from ..pair.geometry import project_disk
from .orca import RVO2

#: The Robotarium's barrier gain (its cubic form).
GAMMA = 100.0
#: The forms of the barrier: name -> the power of ``h``.
FORMS = {"discrete": 1, "robotarium": 3}
#: The maps from a unicycle's point velocity to its wheel command: ours (exact at the step's end, with the grown
#: radius of ``formulations/unicycle.md``) and the Robotarium's (``create_si_to_uni_mapping``: first order,
#: ``v = e . u``, ``omega = e_perp . u / l``, its points kept ``R_i + R_j + 2 l`` apart).
WHEEL_MAPS = ("exact", "robotarium")
#: Who solves the QP: one program for the whole fleet, seeing every robot as it is (the reference of what full
#: coordination reaches), or every robot its own, from its own view (:class:`DecentralisedBarrier`).
SCOPES = ("centralised", "decentralised")
#: Clarabel settings for a program solved once (its data change every step): presolve and equilibration back on.
ONE_SHOT = {"presolve_enable": True, "equilibrate_enable": True}


#: The barrier QP's options (``simulate_fleet(..., method="barrier", **options)``).
OPTIONS = {
    "form": Option("discrete", choice(*FORMS), "the barrier's form: h (discrete) or h^3 (the Robotarium's)",
                   "one of " + ", ".join(map(repr, FORMS))),
    "gamma": Option(None, positive_or_none, "the barrier's gain; None: the form's own", "None or a number > 0"),
    "safety_distance": Option(None, positive_or_none, "the distance each pair keeps [m]; None: its combined radius",
                              "None or a number > 0"),
    "wheel_map": Option("exact", choice(*WHEEL_MAPS), "a unicycle's map from its point's velocity to its wheels",
                        "one of " + ", ".join(map(repr, WHEEL_MAPS))),
    "scope": Option("centralised", choice(*SCOPES), "one QP for the fleet from the truth, or each robot its own",
                    "one of " + ", ".join(map(repr, SCOPES))),
}  # fmt: skip


def check_options(options: dict) -> dict:
    """The barrier's options (:data:`OPTIONS`), checked and completed with their defaults."""
    return check_all(options, OPTIONS, "method 'barrier'")


class BarrierCertificates:
    """The barrier-certificate QP of a fleet: ``step(positions, preferred) -> velocities``."""

    def __init__(self, radius, v_max, gamma: float | None = None, safety_distance: float | None = None,
                 form: str = "discrete", dt: float = RVO2["dt"]):  # fmt: skip
        self.radius = np.asarray(radius, dtype=float)
        self.v_max = np.asarray(v_max, dtype=float)
        self.power = FORMS[form]
        self.gamma = float(gamma if gamma is not None else (1.0 / dt if form == "discrete" else GAMMA))
        self.safety = safety_distance
        n = len(self.radius)
        self.i, self.j = np.triu_indices(n, 1)
        d_s = self.radius[self.i] + self.radius[self.j]
        if safety_distance is not None:
            d_s = np.full(len(self.i), safety_distance)
        self.d_s2 = d_s**2
        self.relaxed = 0
        self.solve_times: list[float] = []

    def step(self, positions, preferred) -> np.ndarray:
        """The safe velocities nearest the preferred ones (N, 2)."""
        import clarabel
        from scipy import sparse

        from ..pair.solvers import CLARABEL_STATUS, clarabel_settings

        x = np.asarray(positions, dtype=float)
        n = len(x)
        u_hat = project_disk(np.asarray(preferred, dtype=float), self.v_max)
        dx = x[self.i] - x[self.j]
        h = np.sum(dx * dx, axis=1) - self.d_s2
        # a row whose right side exceeds what its left side can reach within the speed limits never binds:
        # left out (it only worsens the QP's scaling: gamma h^3 grows as the distance to the sixth power)
        reach = 2.0 * np.hypot(dx[:, 0], dx[:, 1]) * (self.v_max[self.i] + self.v_max[self.j])
        keep = self.gamma * h**self.power <= reach
        ii, jj, dx, h = self.i[keep], self.j[keep], dx[keep], h[keep]
        m = len(ii)
        rows = np.repeat(np.arange(m), 4)
        cols = np.stack([2 * ii, 2 * ii + 1, 2 * jj, 2 * jj + 1], axis=1).ravel()
        vals = np.stack([-2 * dx[:, 0], -2 * dx[:, 1], 2 * dx[:, 0], 2 * dx[:, 1]], axis=1).ravel()
        a_bar = sparse.csc_matrix((vals, (rows, cols)), shape=(m, 2 * n))
        b_bar = self.gamma * h**self.power
        p = sparse.identity(2 * n, format="csc") * 2.0
        q = -2.0 * u_hat.ravel()
        soc = sparse.lil_matrix((3 * n, 2 * n))
        for k in range(n):
            soc[3 * k + 1, 2 * k] = soc[3 * k + 2, 2 * k + 1] = -1.0
        b_soc = np.concatenate([[self.v_max[k], 0.0, 0.0] for k in range(n)])
        start = time.perf_counter()
        for limited in (True, False):
            a = sparse.vstack([a_bar, soc.tocsr()]).tocsc() if limited else a_bar
            b = np.concatenate([b_bar, b_soc]) if limited else b_bar
            cones = [clarabel.NonnegativeConeT(m)] + ([clarabel.SecondOrderConeT(3)] * n if limited else [])
            sol = clarabel.DefaultSolver(sparse.triu(p).tocsc(), q, a, b, cones, clarabel_settings(ONE_SHOT)).solve()
            if CLARABEL_STATUS.get(str(sol.status)) is not None:
                break
            if not limited:
                raise SolverError(f"the barrier-certificate QP failed: {sol.status}", status="failed")
            self.relaxed += 1
        self.solve_times.append(time.perf_counter() - start)
        return project_disk(np.asarray(sol.x, dtype=float).reshape(n, 2), self.v_max)


class DecentralisedBarrier(BarrierCertificates):
    """The barrier certificates decentralised (Wang, Ames & Egerstedt 2017, section V): each robot its own QP.

    Robot i, from its own view of the others (``views[i]``), keeps its share of every pair's barrier,

        minimise |u_i - u_hat_i|^2   subject to   -2 dx_ij . u_i <= w_ij gamma h_ij^p   (every j),   |u_i| <= Vmax_i,

    ``w_ij = Vmax_i / (Vmax_i + Vmax_j)`` (the two shares add up to the centralised row), with ``h_ij`` of its
    estimate of ``dx_ij`` and the safety distance grown by its error bound on j (``extra``), as the fleet's CCA
    is given. A disk cut by half-planes: solved exactly by the robot's program of the decentralised decision
    (:func:`cca_opt.fleet.robot_program.solve_tiers`); when the rows leave no velocity (an estimate closer than
    the safety distance), their least largest violation (counted in ``relaxed``). Built as the centralised one.
    """

    def step(self, views, preferred, extra=None, robots=None) -> np.ndarray:
        """The velocities of ``robots`` (default all), each robot's QP from its own ``views[r]`` (R, N, 2)."""
        from ..fleet.robot_program import solve_tiers

        n = len(self.radius)
        robots = np.arange(n) if robots is None else np.asarray(robots)
        r_n = len(robots)
        u_hat = project_disk(np.asarray(preferred, dtype=float)[robots], self.v_max[robots])
        views = np.asarray(views, dtype=float).reshape(r_n, n, 2)
        own = views[np.arange(r_n), robots]
        dx = own[:, None, :] - views  # x_i - x_j as robot i sees it (R, N, 2)
        d_s = self.radius[robots, None] + self.radius[None, :] if self.safety is None else np.full((r_n, n),
                                                                                                    self.safety)
        if extra is not None:
            d_s = d_s + np.asarray(extra, dtype=float).reshape(r_n, n)
        h = np.sum(dx * dx, axis=2) - d_s**2
        norm2 = 2.0 * np.hypot(dx[..., 0], dx[..., 1])
        share = self.v_max[robots, None] / (self.v_max[robots, None] + self.v_max[None, :])
        beta = share * self.gamma * np.sign(h) * np.abs(h) ** self.power / np.maximum(norm2, 1e-300)
        a = -2.0 * dx / np.maximum(norm2, 1e-300)[..., None]  # unit normals
        active = (np.arange(n)[None, :] != robots[:, None]) & (norm2 > 0) & (beta < self.v_max[robots, None])
        v, _, level = solve_tiers(u_hat, self.v_max[robots], a, beta, active, np.zeros((r_n, n), int),
                                  np.ones((r_n, n)), 1)  # fmt: skip
        self.relaxed += int(np.sum(level[:, 0] > 0))
        return project_disk(v, self.v_max[robots])


def robotarium_wheels(u, headings, look_ahead, v_max, omega_max):
    """The Robotarium's map of point velocities ``u`` to wheel commands (``create_si_to_uni_mapping``), clipped.

    ``v = e(theta) . u`` and ``omega = e_perp(theta) . u / l``: exact for the point's velocity at the
    step's start, first order over the step.
    """
    c, s = np.cos(headings), np.sin(headings)
    v = c * u[:, 0] + s * u[:, 1]
    w = (-s * u[:, 0] + c * u[:, 1]) / look_ahead
    return np.stack([np.clip(v, -v_max, v_max), np.clip(w, -omega_max, omega_max)], axis=1)
