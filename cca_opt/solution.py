"""The result type shared by every method and backend, and its feasibility check."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .encounter import Encounter
from .exceptions import SolverError
from .geometry import cvo, reachable_velocity

#: The program was solved to the backend's full accuracy (for the grids: the
#: lattice optimum; for ``analytic``: the closed form).
OPTIMAL = "optimal"
#: The solver stopped at reduced accuracy, but the point passed the feasibility check.
INACCURATE = "inaccurate"
#: Statuses a returned :class:`Solution` can carry; failures raise :class:`SolverError`.
STATUSES = (OPTIMAL, INACCURATE)

#: Default tolerance of the feasibility check [m/s]: a speed may exceed ``Vmax`` and the
#: relative velocity may lie inside the CVO by at most this distance.
FEASIBILITY_TOL = 1e-6


def residuals(encounter: Encounter, v_a, v_b) -> dict[str, float]:
    """Constraint residuals of a velocity pair, each >= 0 and 0 when satisfied [m/s].

    ``speed_a``/``speed_b``: ``max(0, |V_i| - Vmax_i)``; ``cvo``: the distance from
    ``V_A - V_B`` to the CVO's complement; ``max``: the largest of the three. A pair
    that is not finite has every residual ``inf``.
    """
    v_a = np.asarray(v_a, dtype=float)
    v_b = np.asarray(v_b, dtype=float)
    if v_a.shape == (2,) and v_b.shape == (2,):  # the hot path: plain floats
        ax, ay, bx, by = float(v_a[0]), float(v_a[1]), float(v_b[0]), float(v_b[1])
        finite = math.isfinite(ax) and math.isfinite(ay) and math.isfinite(bx) and math.isfinite(by)
    else:
        finite = bool(np.isfinite(v_a).all() and np.isfinite(v_b).all())
    if not finite:
        return dict.fromkeys(("speed_a", "speed_b", "cvo", "max"), float("inf"))  # NaN or inf: infeasible
    out = {
        "speed_a": float(reachable_velocity(encounter, "a").excess(v_a)),
        "speed_b": float(reachable_velocity(encounter, "b").excess(v_b)),
        "cvo": float(cvo(encounter).penetration(v_a - v_b)),
    }
    out["max"] = max(out.values())
    return out


@dataclass
class Solution:
    """One decision: the velocities of both robots and how they were found.

    Attributes
    ----------
    v_a, v_b : ndarray, shape (2,)
        Next velocities ``V_A``, ``V_B`` [m/s].
    cost : float
        FCCA cost ``J_A(V_A) + J_B(V_B)`` of the returned pair, whatever the method,
        so that methods compare on one scale.
    side : {"left", "right"} or None
        Half-plane of the CVO's complement holding ``V_A - V_B``; None when no
        collision was predicted and the own optima are returned.
    status : str
        One of :data:`STATUSES`.
    method, backend : str
        What produced it.
    solve_time : float
        Wall time of the decision [s] (collision check and backend; not the input
        validation or the final feasibility check).
    overlap : bool
        The robots already touch or overlap (``d <= R_A + R_B``): a degraded state in
        which the only admissible relative velocities move them apart.
    extras : dict
        Backend details (lattice size, iterations, per-side costs, ...).
    """

    v_a: np.ndarray
    v_b: np.ndarray
    cost: float
    side: str | None
    status: str
    method: str
    backend: str
    solve_time: float = 0.0
    overlap: bool = False
    extras: dict = field(default_factory=dict)

    @property
    def relative_velocity(self) -> np.ndarray:
        """``V_A - V_B``."""
        return self.v_a - self.v_b

    @property
    def collision_predicted(self) -> bool:
        """Whether the own optima predicted a collision (a side had to be chosen)."""
        return self.side is not None

    def residuals(self, encounter: Encounter) -> dict[str, float]:
        """Constraint residuals of this solution for ``encounter`` (see :func:`residuals`)."""
        return residuals(encounter, self.v_a, self.v_b)

    def is_feasible(self, encounter: Encounter, tol: float = FEASIBILITY_TOL) -> bool:
        """Whether every residual is at most ``tol``."""
        return self.residuals(encounter)["max"] <= tol

    def verify(self, encounter: Encounter, tol: float = FEASIBILITY_TOL) -> Solution:
        """Return ``self`` if feasible within ``tol``, else raise :class:`SolverError`."""
        res = self.residuals(encounter)
        if not res["max"] <= tol:
            raise SolverError(
                f"{self.method}/{self.backend} returned an infeasible point "
                f"(residuals {res}, tolerance {tol:g}): V_A={self.v_a.tolist()}, "
                f"V_B={self.v_b.tolist()}",
                status=self.status,
                extras={"residuals": res, **self.extras},
            )
        return self

    def to_dict(self) -> dict:
        """Plain-Python view (JSON-serialisable)."""
        return {
            "v_a": self.v_a.tolist(),
            "v_b": self.v_b.tolist(),
            "cost": self.cost,
            "side": self.side,
            "status": self.status,
            "method": self.method,
            "backend": self.backend,
            "solve_time": self.solve_time,
            "overlap": self.overlap,
            "extras": self.extras,
        }
