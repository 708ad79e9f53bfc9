"""The result type shared by every method and backend, and its feasibility check."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..exceptions import ProblemError, SolverError
from ..status import INACCURATE, INFEASIBLE, OPTIMAL, RELAXED, STATUSES
from .encounter import Encounter
from .geometry import CVO, SEPARATION, cvo, norm

__all__ = ["FEASIBILITY_TOL", "INACCURATE", "OPTIMAL", "RELAXED", "STATUSES", "Solution", "residuals"]

#: Default tolerance of the feasibility check, relative to the speed scale: a speed may
#: exceed ``Vmax_i`` by ``tol * Vmax_i``, and the relative velocity may lie inside the CVO
#: by ``tol * (Vmax_A + Vmax_B)``.
FEASIBILITY_TOL = 1e-6

_KEYS = ("speed_a", "speed_b", "cvo", "max")


def residuals(encounter: Encounter, v_a, v_b, geometry: CVO | None = None) -> dict[str, float]:
    """Constraint residuals of a velocity pair, relative to the speed scale; each >= 0, 0 when met.

    ``speed_a``/``speed_b``: ``max(0, |V_i| - Vmax_i) / Vmax_i``; ``cvo``: the distance from
    ``V_A - V_B`` to the admissible pieces of ``geometry`` (default: the encounter's CVO,
    infinite horizon), over ``Vmax_A + Vmax_B``; ``max``: the largest. A pair that is not
    finite has every residual ``inf``.
    """
    v_a = np.asarray(v_a, dtype=float)
    v_b = np.asarray(v_b, dtype=float)
    if not (np.isfinite(v_a).all() and np.isfinite(v_b).all()):
        return dict.fromkeys(_KEYS, math.inf)  # NaN or inf: infeasible
    g = cvo(encounter) if geometry is None else geometry
    out = {
        "speed_a": max(0.0, float(norm(v_a)) - encounter.v_max_a) / encounter.v_max_a,
        "speed_b": max(0.0, float(norm(v_b)) - encounter.v_max_b) / encounter.v_max_b,
        "cvo": float(g.penetration(v_a - v_b)) / (encounter.v_max_a + encounter.v_max_b),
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
        so that methods compare on one scale (lower is better; negative when the
        robots make progress along their desired directions).
    side : {"left", "right", "front", "apart"} or None
        The piece of the CVO's complement holding ``V_A - V_B``: a leg of the cone, the
        horizon's front piece, or, when the robots already touch or overlap, the
        separating piece ``"apart"``; None when no collision was predicted and the own
        optima are returned.
    status : str
        One of :data:`STATUSES`: ``"optimal"`` (certified: ``extras["certificate"]``),
        ``"inaccurate"`` (feasible, not certified).
    method, backend : str
        What produced it.
    solve_time : float
        Wall time of the decision [s] (collision check, backend and certificate; not the
        input validation or the final feasibility check).
    overlap : bool
        The robots already touch or overlap (``d <= R_A + R_B``): a degraded state in
        which the answer is the cheapest pair that separates them (piece ``"apart"``).
    extras : dict
        Backend details, one schema for all (:data:`cca_opt.pair.candidate.EXTRAS`).
    horizon : float
        The time horizon ``tau`` [s] the decision used (``inf``: the paper's cone).
    separation : float
        The ``"apart"`` piece's separating speed, a fraction of ``Vmax_A + Vmax_B``.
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
    horizon: float = math.inf
    separation: float = SEPARATION

    @property
    def piece(self) -> str | None:
        """The piece holding ``V_A - V_B`` (the same as :attr:`side`)."""
        return self.side

    @property
    def relative_velocity(self) -> np.ndarray:
        """``V_A - V_B``."""
        return self.v_a - self.v_b

    def geometry(self, encounter: Encounter) -> CVO:
        """The pieces this solution was checked against."""
        return cvo(encounter, self.horizon, self.separation)

    def residuals(self, encounter: Encounter) -> dict[str, float]:
        """Constraint residuals of this solution for ``encounter`` (see :func:`residuals`)."""
        if not isinstance(encounter, Encounter):
            raise ProblemError(f"encounter must be a cca_opt.Encounter, got {type(encounter).__name__}")
        return residuals(encounter, self.v_a, self.v_b, self.geometry(encounter))

    def is_feasible(self, encounter: Encounter, tol: float = FEASIBILITY_TOL) -> bool:
        """Whether every residual is at most ``tol``."""
        return self.residuals(encounter)["max"] <= tol

    def verify(self, encounter: Encounter, tol: float = FEASIBILITY_TOL, geometry: CVO | None = None) -> Solution:
        """Return ``self`` if feasible within ``tol``, else raise :class:`SolverError`."""
        res = residuals(encounter, self.v_a, self.v_b, geometry or self.geometry(encounter))
        if not res["max"] <= tol:
            raise SolverError(
                f"{self.method}/{self.backend} returned an infeasible point "
                f"(relative residuals {res}, tolerance {tol:g}): V_A={self.v_a.tolist()}, "
                f"V_B={self.v_b.tolist()}",
                status=INFEASIBLE,
                extras={"residuals": res, "backend_status": self.status, **self.extras},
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
            "horizon": self.horizon,
            "separation": self.separation,
            "extras": self.extras,
        }
