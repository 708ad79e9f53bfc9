"""The encounter: the data of one joint decision of two robots (``formulations/model.md`` §1)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .. import _validate
from ..exceptions import ProblemError
from .geometry import unit

#: The control period of the paper's experiments (Table 1) [s]: the default step of a decision, a
#: :class:`~cca_opt.Controller` and an estimator.
TIME_STEP = 0.5
#: Paper Table 1 defaults.
TABLE1 = {"radius": 1.0, "v_max": 1.0, "dt": TIME_STEP, "reaction_radius": 7.0, "noise": 0.05}

#: A previous velocity may exceed its robot's speed limit by this fraction at most (the
#: feasibility check's default tolerance): a robot cannot have moved faster than it can.
PREVIOUS_SPEED_TOL = 1e-6


def check_previous_speed(name: str, v, v_max: float) -> None:
    """Raise :class:`ProblemError` if ``|v| > v_max (1 + PREVIOUS_SPEED_TOL)``."""
    speed = float(np.hypot(v[0], v[1]))
    if speed > v_max * (1.0 + PREVIOUS_SPEED_TOL):
        raise ProblemError(
            f"{name} has speed {speed:.6g}, above the speed limit {v_max:.6g} (a previous velocity "
            f"must lie in the robot's speed disk; clip it to the limit or raise the limit)"
        )


@dataclass(frozen=True, eq=False)
class Encounter:
    """One decision of robots A and B.

    Parameters
    ----------
    p_a, p_b : array_like, shape (2,)
        Positions ``p_i`` [m].
    v_a, v_b : array_like, shape (2,)
        Previous velocities ``v_i`` (executed during the last step) [m/s].
    r_a, r_b : float
        Desired directions ``r_i`` [rad] (navigation subtask "move toward a direction").
    radius_a, radius_b : float
        Radii ``R_i`` > 0 [m]. Default 1.0 (paper Table 1).
    v_max_a, v_max_b : float
        Maximum speeds ``Vmax_i`` > 0 [m/s]. Default 1.0 (paper Table 1).
    w_v : float
        Weight of the navigation evaluation ``J_v``, >= 0. Default 1.0.
    w_e : float
        Weight of the energy evaluation ``J_e``, > 0. Default 1.0.

    Raises
    ------
    ProblemError
        If a field is not finite, has the wrong shape or is out of range (a previous
        speed above its limit among them, beyond :data:`PREVIOUS_SPEED_TOL`); the
        message names the field, its value and what is allowed.
    """

    p_a: np.ndarray
    p_b: np.ndarray
    v_a: np.ndarray
    v_b: np.ndarray
    r_a: float
    r_b: float
    radius_a: float = TABLE1["radius"]
    radius_b: float = TABLE1["radius"]
    v_max_a: float = TABLE1["v_max"]
    v_max_b: float = TABLE1["v_max"]
    w_v: float = 1.0
    w_e: float = 1.0
    _key: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        setv = object.__setattr__
        for name in ("p_a", "p_b", "v_a", "v_b"):
            setv(self, name, _validate.vector2(name, getattr(self, name)))
        for name in ("r_a", "r_b"):
            setv(self, name, _validate.real(name, getattr(self, name)))
        for name in ("radius_a", "radius_b", "v_max_a", "v_max_b"):
            setv(self, name, _validate.real(name, getattr(self, name), low=0.0))
        setv(self, "w_v", _validate.real("w_v", self.w_v, low=0.0, strict=False))
        setv(self, "w_e", _validate.real("w_e", self.w_e, low=0.0))
        check_previous_speed("v_a", self.v_a, self.v_max_a)
        check_previous_speed("v_b", self.v_b, self.v_max_b)
        setv(
            self,
            "_key",
            (
                *self.p_a,
                *self.p_b,
                *self.v_a,
                *self.v_b,
                self.r_a,
                self.r_b,
                self.radius_a,
                self.radius_b,
                self.v_max_a,
                self.v_max_b,
                self.w_v,
                self.w_e,
            ),
        )

    def __eq__(self, other):
        if not isinstance(other, Encounter):
            return NotImplemented
        return self._key == other._key

    def __hash__(self):
        return hash(self._key)

    def swapped(self) -> Encounter:
        """Return B's view of the same encounter: the roles of A and B exchanged."""
        return Encounter(
            p_a=self.p_b,
            p_b=self.p_a,
            v_a=self.v_b,
            v_b=self.v_a,
            r_a=self.r_b,
            r_b=self.r_a,
            radius_a=self.radius_b,
            radius_b=self.radius_a,
            v_max_a=self.v_max_b,
            v_max_b=self.v_max_a,
            w_v=self.w_v,
            w_e=self.w_e,
        )

    def replace(self, **changes) -> Encounter:
        """Return a copy with some fields changed (validated like the constructor)."""
        fields = {name: getattr(self, name) for name in _FIELDS}
        fields.update(changes)
        return Encounter(**fields)

    def to_dict(self) -> dict:
        """Return the fields as plain Python values (JSON-serialisable)."""
        out = {}
        for name in _FIELDS:
            value = getattr(self, name)
            out[name] = value.tolist() if isinstance(value, np.ndarray) else value
        return out

    @property
    def combined_radius(self) -> float:
        """``R_A + R_B`` [m]."""
        return self.radius_a + self.radius_b

    @property
    def distance(self) -> float:
        """Centre distance ``d = |p_B - p_A|`` [m]."""
        return float(np.hypot(*(self.p_b - self.p_a)))


_FIELDS = (
    "p_a",
    "p_b",
    "v_a",
    "v_b",
    "r_a",
    "r_b",
    "radius_a",
    "radius_b",
    "v_max_a",
    "v_max_b",
    "w_v",
    "w_e",
)


def paper_encounter(beta: float, distance: float = 10.0, v_max: float = 1.0, **fields) -> Encounter:
    """Return the paper's encounter geometry for crossing angle ``beta`` [rad] (``formulations/model.md`` §6).

    Robot A heads along ``r_a = 0`` and B along ``r_b = beta``; robot i is at
    ``-distance * e(r_i)`` and moves at ``v_max * e(r_i)``, so that both would reach
    the origin together. ``|beta| <= 2 pi`` (a larger angle is likely in degrees: ``np.radians``).
    """
    beta = _validate.real("beta", beta)
    if abs(beta) > 2.0 * math.pi:
        raise ProblemError(f"beta is an angle in radians, within [-2 pi, 2 pi]; got {beta:g} (in degrees? "
                           f"np.radians({beta:g}) = {math.radians(beta):.6g})")  # fmt: skip
    distance = _validate.real("distance", distance, low=0.0)
    v_max = _validate.real("v_max", v_max, low=0.0)
    e_a = np.array([1.0, 0.0])
    e_b = unit(beta, numpy=True)
    base = dict(
        p_a=-distance * e_a,
        p_b=-distance * e_b,
        v_a=v_max * e_a,
        v_b=v_max * e_b,
        r_a=0.0,
        r_b=beta,
        v_max_a=v_max,
        v_max_b=v_max,
    )
    base.update(fields)
    return Encounter(**base)
