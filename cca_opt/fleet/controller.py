"""One robot's CCA controller for a user's own loop (``formulations/decentralised.md``).

:class:`Controller` holds a robot's parameters, the decision's options and its memory (the piece
it kept against each neighbour, for ``hysteresis``, and its estimator's tracks), and turns the
robot's own state and what it perceives of its neighbours into one :func:`~cca_opt.decide` call.
Tests: ``tests/test_decision.py``.
"""

from __future__ import annotations

import numpy as np

from .. import _validate
from ..exceptions import ProblemError
from .decision import check_decide_options, decide_many
from .estimation import Tracker, check_risk, safety_extra
from .robots import Fleet


def _state(name: str, data, defaults: dict) -> dict:
    if not isinstance(data, dict):
        raise ProblemError(f"{name} must be a dict with position, velocity and a goal or a direction, got {data!r}")
    allowed = {"position", "velocity", "goal", "direction", "radius", "v_max", "w_v", "w_e", "pref_speed", "arrival",
               "cooperative", "id", "heading"}  # fmt: skip
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise ProblemError(f"{name}: unknown field(s) {', '.join(unknown)}; allowed: {', '.join(sorted(allowed))}")
    for key in ("position", "velocity"):
        if key not in data:
            raise ProblemError(f"{name} needs {key!r}")
    out = {**defaults, **data}
    walker = out.get("cooperative", True) is False and "goal" not in out and "direction" not in out
    if ("goal" in out) == ("direction" in out) and not walker:  # a walker keeps its velocity: it needs neither
        raise ProblemError(f"{name} needs exactly one of 'goal' and 'direction' (a non-cooperative one may have "
                           "neither)")  # fmt: skip
    return out


class Controller:
    """One robot's CCA controller for a user's own loop.

    It holds the robot's parameters, the decision's options, and its memory: the piece
    it kept against each neighbour (by the neighbour's ``id``), for ``hysteresis``.

    ``ctrl.step(own, neighbours, obstacles) -> (velocity, info)``: ``own`` is a dict with
    ``position``, ``velocity`` and ``goal`` (a position) or ``direction`` (radians);
    each neighbour a dict with ``position``, ``velocity``, ``goal`` or ``direction``, and
    optionally ``radius``, ``v_max``, ``cooperative`` (default True: it runs CCA too) and ``id``.

    Parameters
    ----------
    radius, v_max, w_v, w_e, pref_speed, arrival : float
        This robot's parameters (and the defaults of its neighbours' radius and ``v_max``).
    estimator : {"none", "kalman"}
        ``kalman``: each neighbour's ``position`` is taken as an observation, fused by a
        Kalman filter per ``id`` (:class:`cca_opt.fleet.estimation.Tracker`; its ``velocity`` as
        the observed velocity over the last ``dt``); ``none``: positions are used as given.
    risk : float
        ``eps`` in ``[0, 0.5)``: the combined radius with each neighbour grows by
        ``z_(1-eps)`` standard deviations of its estimate (``formulations/perception.md``).
    noise, sigma : float
        The observation noise model: a fixed ``sigma`` [m], or ``noise * l^2`` at distance ``l``.
    dt : float
        The time between calls of :meth:`step` [s]: the decision's ``time_step`` (every pair is kept
        apart over it) and the estimator's period.
    kinematics, look_ahead, omega_max :
        ``"unicycle"``: a differential-drive robot (``formulations/unicycle.md``); ``step`` then takes
        each robot's ``heading`` and returns the wheel commands ``(v, omega)``, the velocities given
        being the points' ahead; an estimator tracks each neighbour's point (its ``position`` and
        ``heading`` as observed).
    estimator_options : dict, optional
        The tracker's ``process_noise`` and ``velocity_noise``.
    **options
        Options of :func:`decide` (``horizon``, ``reaction_radius``, ``max_neighbours``,
        ``margin``, ``hysteresis``, ``tie_break``, ...).
    """

    def __init__(self, radius: float = 1.0, v_max: float = 1.0, w_v: float = 1.0, w_e: float = 1.0,
                 pref_speed: float | None = None, arrival: float = 1.0, estimator: str = "none", risk: float = 0.0,
                 noise: float = 0.0, sigma: float = 0.0, dt: float = 0.5, estimator_options: dict | None = None,
                 kinematics: str = "holonomic", look_ahead: float | None = None, omega_max: float | None = None,
                 **options):  # fmt: skip
        self.params = {
            "radius": _validate.real("radius", radius, low=0.0),
            "v_max": _validate.real("v_max", v_max, low=0.0),
            "w_v": _validate.real("w_v", w_v, low=0.0, strict=False),
            "w_e": _validate.real("w_e", w_e, low=0.0),
            "arrival": _validate.real("arrival", arrival, low=0.0),
        }
        if pref_speed is not None:
            self.params["pref_speed"] = _validate.real("pref_speed", pref_speed, low=0.0)
        self.options = check_decide_options({"time_step": _validate.real("dt", dt, low=0.0), **options})
        from .robots import KINEMATICS

        self.kinematics = _validate.choice("kinematics", kinematics, KINEMATICS)
        self.unicycle = {"look_ahead": look_ahead, "omega_max": omega_max}
        self.memory: dict = {}
        self.risk = check_risk(risk)
        self.tracker = Tracker(estimator, dt=dt, noise=noise, sigma=sigma,
                               reaction_radius=self.options["reaction_radius"],
                               v_scale=self.params["v_max"], options=estimator_options)  # fmt: skip

    def step(self, own: dict, neighbours=(), obstacles=()) -> tuple[np.ndarray, dict]:
        """This robot's next velocity, and what the decision used."""
        me = _state("own", own, self.params)
        others = [_state(f"neighbours[{k}]", nb, {"radius": self.params["radius"], "v_max": self.params["v_max"]})
                  for k, nb in enumerate(neighbours)]  # fmt: skip
        states = [me, *others]
        fleet = Fleet(
            positions=[s["position"] for s in states],
            velocities=[s["velocity"] for s in states],
            directions=[s.get("direction", np.nan) for s in states],
            goals=[s.get("goal", (np.nan, np.nan)) for s in states],
            radius=[s["radius"] for s in states],
            v_max=[s["v_max"] for s in states],
            w_v=[s.get("w_v", self.params["w_v"]) for s in states],
            w_e=[s.get("w_e", self.params["w_e"]) for s in states],
            pref_speed=[s.get("pref_speed", s["v_max"]) for s in states],
            arrival=[s.get("arrival", self.params["arrival"]) for s in states],
            cooperative=[True] + [bool(s.get("cooperative", True)) for s in others],
            **self._kinematics(states),
        )
        ids = [s.get("id", k) for k, s in enumerate(others)]
        seen: dict = {}
        for k, i in enumerate(ids):
            if i in seen:
                raise ProblemError(f"neighbours[{seen[i]}] and neighbours[{k}] have the same id {i!r}; each "
                                   "neighbour needs its own (the controller remembers each by its id)")  # fmt: skip
            seen[i] = k
        prefer = [{k + 1: self.memory[i] for k, i in enumerate(ids) if i in self.memory}]
        perceived, pair_margin, stds = self._estimates(fleet, ids, [s.get("velocity") for s in others])
        d = decide_many(fleet, [0], obstacles, prefer=prefer, perceived=perceived, pair_margin=pair_margin,
                        **self.options)[0]  # fmt: skip
        for j, piece in d.pieces.items():
            if isinstance(j, int) and piece in ("left", "right"):
                self.memory[ids[j - 1]] = piece
        info = {"status": d.status, "neighbours": [ids[j - 1] for j in d.neighbours],
                "pieces": {ids[j - 1] if isinstance(j, int) else j: p for j, p in d.pieces.items()}, **d.extras}
        if stds is not None:
            info["estimates"] = {i: {"position": perceived[0, k + 1].copy(), "std": stds[k]} for k, i in enumerate(ids)
                                 if stds[k] is not None}  # fmt: skip
        if self.kinematics == "unicycle":  # the wheel commands, and the point's velocity in info
            info["point_velocity"] = d.velocity
            return d.extras["wheels"], info
        return d.velocity, info

    def _kinematics(self, states) -> dict:
        """A unicycle fleet's fields: each robot's heading (given, else its velocity's direction)."""
        if self.kinematics != "unicycle":
            return {}
        if "heading" not in states[0]:
            raise ProblemError("own needs 'heading' [rad] for a unicycle Controller")
        heads = [s["heading"] if "heading" in s else float(np.arctan2(s["velocity"][1], s["velocity"][0]))
                 for s in states]  # fmt: skip
        return {"kinematics": "unicycle", "headings": heads, "look_ahead": self.unicycle["look_ahead"],
                "omega_max": self.unicycle["omega_max"]}  # fmt: skip

    def _estimates(self, fleet, ids, velocities):
        """The neighbours' estimated positions, the radius added for each, their std (None: used as given)."""
        plain = self.tracker.estimator == "none" and not self.risk and not (self.tracker.noise or self.tracker.sigma)
        if plain or not ids:
            return None, None, None
        at = fleet.positions
        if self.kinematics == "unicycle":  # the decision runs on the points ahead: their estimates are tracked
            from .unicycle import control_points

            at = control_points(fleet.positions, fleet.headings, fleet.look_ahead)
        own = at[0]
        perceived = at[None].copy()
        margin = np.zeros((1, len(fleet)))
        stds: list = []
        for k, i in enumerate(ids):
            est = self.tracker.observe(i, own, at[k + 1], velocities[k])
            if est is None:  # beyond the reaction radius: as given (decide ignores it)
                stds.append(None)
                continue
            perceived[0, k + 1] = est.position
            margin[0, k + 1] = safety_extra(est, 0.0, self.risk)
            stds.append(est.std)
        self.tracker.forget([i for i, s in zip(ids, stds) if s is not None])
        return perceived, margin, stds

    def reset(self) -> None:
        """Forget the pieces kept against the neighbours, and the estimator's tracks."""
        self.memory.clear()
        self.tracker.forget()


__all__ = ["Controller"]
