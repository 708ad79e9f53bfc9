"""Scenarios of the closed-loop experiments (``formulations/model.md`` §6)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import _validate
from ..exceptions import ProblemError
from ..pair.encounter import TABLE1
from ..pair.geometry import unit

#: The paper's three geometries: crossing angle beta between the desired directions.
PAPER_SCENARIOS = {"orthogonal": np.pi / 2, "face_to_face": np.pi, "aslant": 3 * np.pi / 4}


@dataclass(frozen=True, eq=False)
class Scenario:
    """Initial state and parameters of a two-robot run; index 0 is robot A, 1 is robot B.

    Parameters
    ----------
    positions : array_like, shape (2, 2)
        Start positions [m].
    velocities : array_like, shape (2, 2)
        Velocities before the first step [m/s].
    directions : array_like, shape (2,)
        Desired directions ``r_i`` [rad].
    radius, v_max : float or pair
        Radii and speed limits (paper Table 1: 1 m, 1 m/s).
    w_v, w_e : float
        Weights of the evaluation functions (1 in the paper).
    duration, dt : float
        Simulated time and sampling period [s] (paper: 20 s, 0.5 s).
    reaction_radius : float
        Perceived distance beyond which a robot ignores the other [m] (paper: 7 m).
    name : str
    """

    positions: np.ndarray
    velocities: np.ndarray
    directions: np.ndarray
    radius: np.ndarray = field(default=TABLE1["radius"])
    v_max: np.ndarray = field(default=TABLE1["v_max"])
    w_v: float = 1.0
    w_e: float = 1.0
    duration: float = 20.0
    dt: float = TABLE1["dt"]
    reaction_radius: float = TABLE1["reaction_radius"]
    name: str = "custom"

    def __post_init__(self):
        setv = object.__setattr__
        setv(self, "positions", _validate.points("positions", self.positions, 2))
        setv(self, "velocities", _validate.points("velocities", self.velocities, 2))
        setv(self, "directions", _validate.per_robot("directions", self.directions, 2))
        setv(self, "radius", _validate.per_robot("radius", self.radius, 2, low=0.0))
        setv(self, "v_max", _validate.per_robot("v_max", self.v_max, 2, low=0.0))
        setv(self, "w_v", _validate.real("w_v", self.w_v, low=0.0, strict=False))
        setv(self, "w_e", _validate.real("w_e", self.w_e, low=0.0))
        setv(self, "duration", _validate.real("duration", self.duration, low=0.0))
        setv(self, "dt", _validate.real("dt", self.dt, low=0.0))
        setv(self, "reaction_radius", _validate.real("reaction_radius", self.reaction_radius, low=0.0))
        if not isinstance(self.name, str):
            raise ProblemError(f"name must be a string, got {self.name!r}")
        for arr in (self.positions, self.velocities, self.directions, self.radius, self.v_max):
            arr.setflags(write=False)

    @property
    def steps(self) -> int:
        """Number of decisions, ``round(duration / dt)``."""
        return max(1, int(round(self.duration / self.dt)))

    @classmethod
    def crossing(
        cls,
        beta: float,
        distance: float = 10.0,
        v_max: float = TABLE1["v_max"],
        radius: float = TABLE1["radius"],
        name: str | None = None,
        **kw,
    ) -> Scenario:
        """The paper's geometry for crossing angle ``beta`` [rad] (``formulations/model.md`` §6).

        ``r_A = 0``, ``r_B = beta``; robot i starts at ``-distance e(r_i)`` moving at
        ``v_max e(r_i)``, so that both would reach the origin together.
        """
        beta = _validate.real("beta", beta)
        distance = _validate.real("distance", distance, low=0.0)
        dirs = np.array([0.0, beta])
        e = unit(dirs)
        v_max_arr = _validate.per_robot("v_max", v_max, 2, low=0.0)
        return cls(
            positions=-distance * e,
            velocities=v_max_arr[:, None] * e,
            directions=dirs,
            radius=radius,
            v_max=v_max_arr,
            name=name or f"crossing_{np.degrees(beta):g}deg",
            **kw,
        )

    def mirrored(self) -> Scenario:
        """The scenario reflected in the x axis (y -> -y, r -> -r): left and right swap."""
        flip = np.array([1.0, -1.0])
        return Scenario(
            self.positions * flip,
            self.velocities * flip,
            -self.directions,
            self.radius,
            self.v_max,
            self.w_v,
            self.w_e,
            self.duration,
            self.dt,
            self.reaction_radius,
            f"{self.name}_mirrored",
        )

    def to_dict(self) -> dict:
        """Plain-Python view (JSON-serialisable)."""
        out = {}
        for name in (
            "positions",
            "velocities",
            "directions",
            "radius",
            "v_max",
            "w_v",
            "w_e",
            "duration",
            "dt",
            "reaction_radius",
            "name",
        ):
            value = getattr(self, name)
            out[name] = value.tolist() if isinstance(value, np.ndarray) else value
        return out


def get_scenario(scenario) -> Scenario:
    """A :class:`Scenario` from itself, a paper name, ``"crossing:<degrees>"`` or a dict of fields."""
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, dict):
        allowed = tuple(Scenario.__dataclass_fields__)
        unknown = sorted(set(scenario) - set(allowed))
        if unknown:
            raise ProblemError(
                f"unknown scenario field(s) {', '.join(map(repr, unknown))}; allowed: {', '.join(allowed)}"
            )
        return Scenario(**scenario)
    if isinstance(scenario, str):
        if scenario in PAPER_SCENARIOS:
            return Scenario.crossing(PAPER_SCENARIOS[scenario], name=scenario)
        if scenario.startswith("crossing:"):
            try:
                deg = float(scenario.split(":", 1)[1])
            except ValueError as exc:
                raise ProblemError(f"scenario {scenario!r}: expected 'crossing:<degrees>'") from exc
            if not (np.isfinite(deg) and 0.0 < deg <= 180.0):  # the angle between the desired directions: (0, 180]
                raise ProblemError(f"scenario {scenario!r}: the crossing angle must be in (0, 180] degrees, "
                                   f"got {deg:g}")  # fmt: skip
            return Scenario.crossing(np.radians(deg), name=f"crossing_{deg:g}deg")
    raise ProblemError(
        f"scenario must be a Scenario, a dict of its fields, one of {', '.join(PAPER_SCENARIOS)} "
        f"or 'crossing:<degrees>'; got {scenario!r}"
    )
