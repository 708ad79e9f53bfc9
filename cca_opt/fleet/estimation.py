"""Perception: each robot's estimates of its neighbours, and the risk-bounded safety margin.

``formulations/perception.md`` derives both; tests: ``tests/test_estimation.py``.

- :class:`Tracker` is one robot's estimator of its neighbours' states from its own
  observations. ``estimator="none"`` passes each observation through (the paper: the
  latest noisy sample, with its noise as covariance); ``"kalman"`` runs a
  constant-velocity Kalman filter per neighbour, whose measurement noise comes from the
  noise model at the estimated distance, with track start and loss at the reaction radius.
- :func:`safety_extra` turns an estimate into the radius the deciding robot adds to the
  pair's combined radius: ``margin * std`` (the fixed margin, ``kappa``) plus the
  risk-bounded inflation :func:`risk_extra`, ``z_(1-eps)`` standard deviations of the
  position along its worst direction, which bounds the probability that the chosen
  relative velocity lies in the true CVO by ``eps``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from statistics import NormalDist

import numpy as np

from .. import _validate
from ..exceptions import ProblemError

#: The risk of each pair's contact per step under noisy perception, unless given (the chance constraint of
#: ``formulations/decentralised.md``): the simulators' and the Controller's default.
DEFAULT_RISK = 0.01
#: The estimators: ``"none"`` (the paper) and ``"kalman"``.
ESTIMATORS = ("none", "kalman")

#: The tracker's options, their defaults and what they may be.
TRACKER_OPTIONS = {
    "process_noise": (0.01, "q: the spectral density of the white acceleration [m^2/s^3], a number >= 0"),
    "velocity_noise": (1e-3, "the standard deviation of an observed velocity [m/s], a number > 0"),
}


def noise_std(distance, noise: float = 0.05, sigma: float = 0.0):
    """The observation's standard deviation: a fixed ``sigma``, or the paper's ``noise * l^2``."""
    d = np.asarray(distance, dtype=float)
    return np.full_like(d, sigma) if sigma else noise * d**2


#: ``risk`` is below this: ``z_(1-eps)`` is 0 at ``eps = 1/2`` and negative above, where the margin would shrink.
RISK_MAX = 0.5


def check_risk(risk) -> float:
    """``risk`` as a float in ``[0, 0.5)`` (0: off), or raise :class:`ProblemError`.

    The one check of every entry that takes a risk (``simulate``, ``simulate_fleet``, ``Controller``,
    ``cca-opt simulate`` and ``crowd --risk``): at ``eps >= 1/2`` the quantile ``z_(1-eps)`` is 0 or
    negative, and the risk-bounded inflation would leave the radius as it is or shrink it.
    """
    r = _validate.real("risk", risk, low=0.0, strict=False)
    if not r < RISK_MAX:
        raise ProblemError(f"risk must be a probability in [0, {RISK_MAX:g}) (0: off; at {RISK_MAX:g} and above "
                           f"z_(1-risk) <= 0 would shrink the radius), got {_validate._show(risk)}")  # fmt: skip
    return r


def check_estimator(estimator) -> str:
    """``estimator`` as one of :data:`ESTIMATORS`, or raise :class:`ProblemError`."""
    if not isinstance(estimator, str) or estimator not in ESTIMATORS:
        raise ProblemError(f"unknown estimator {estimator!r}; estimators: {', '.join(ESTIMATORS)}")
    return estimator


def check_tracker_options(options: dict | None) -> dict:
    """The tracker's options with defaults filled in; unknown or bad ones raise :class:`ProblemError`."""
    options = dict(options or {})
    unknown = sorted(set(options) - set(TRACKER_OPTIONS))
    if unknown:
        raise ProblemError(f"unknown estimator option(s) {', '.join(unknown)}; allowed: {', '.join(TRACKER_OPTIONS)}")
    out = {k: d for k, (d, _) in TRACKER_OPTIONS.items()}
    if "process_noise" in options:
        out["process_noise"] = _validate.real("process_noise", options["process_noise"], low=0.0, strict=False)
    if "velocity_noise" in options:
        out["velocity_noise"] = _validate.real("velocity_noise", options["velocity_noise"], low=0.0)
    return out


@dataclass
class Estimate:
    """What a robot believes about one neighbour."""

    position: np.ndarray  # (2,) the estimated position
    velocity: np.ndarray | None  # (2,) the estimated velocity (None: not estimated)
    cov: np.ndarray  # (2, 2) the position's covariance
    measurements: int  # the observations fused into it
    sigma: float | None = None  # the observation's own standard deviation (estimator "none")
    #: The standard deviation of the error should the neighbour be within the distance asked for now
    #: (:meth:`Tracker.observe`'s ``within``): the noise's own at the distances it could then have had.
    within_std: float | None = None

    @property
    def std(self) -> float:
        """The largest standard deviation of the position (the root of the covariance's largest eigenvalue)."""
        if self.sigma is not None:
            return self.sigma
        return float(math.sqrt(max(0.0, np.linalg.eigvalsh(self.cov)[-1])))


class _Track:
    """A constant-velocity Kalman filter on one neighbour whose velocity is not observed: state ``(p, v)``, ``P``."""

    def __init__(self, z, r_pos: float, v_scale: float):
        self.x = np.concatenate([z, np.zeros(2)])
        self.P = np.zeros((4, 4))
        self.P[:2, :2] = r_pos * np.eye(2)
        self.P[2:, 2:] = v_scale**2 * np.eye(2)
        self.n = 1

    def predict(self, dt: float, q: float) -> None:
        """Move the state ``dt`` ahead under white acceleration of density ``q``."""
        f = np.eye(4)
        f[0, 2] = f[1, 3] = dt
        qb = q * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
        self.x = f @ self.x
        self.P = f @ self.P @ f.T + np.kron(qb, np.eye(2))  # order (px, py, vx, vy)

    def update(self, z, r_pos: float) -> None:
        """Fuse a position observation with covariance ``r_pos * I`` (Joseph form)."""
        h = np.zeros((2, 4))
        h[0, 0] = h[1, 1] = 1.0
        s = self.P[:2, :2] + r_pos * np.eye(2)
        k = np.linalg.solve(s, self.P[:2, :]).T
        self.x = self.x + k @ (z - self.x[:2])
        a = np.eye(4) - k @ h
        self.P = a @ self.P @ a.T + r_pos * (k @ k.T)
        self.P = 0.5 * (self.P + self.P.T)
        self.n += 1

    def estimate(self) -> Estimate:
        return Estimate(self.x[:2].copy(), self.x[2:].copy(), self.P[:2, :2].copy(), self.n)


class _KnownVelocityTrack:
    """The constant-velocity filter when the neighbour's velocity over each interval is observed.

    The position then moves by the known ``v dt`` plus a random walk of variance ``w`` per
    step (the velocity's observation error and the process noise); with isotropic noise
    the covariance stays ``P I``, and the filter is a scalar recursion. Because the
    observation's variance depends on the distance at which it was made, the filter is
    re-run over the track's observations (at most :data:`WINDOW`) with each variance
    evaluated at the current estimate of that past position (``ITERATIONS`` passes): the
    early, far and noisy observations are then weighted by their true worth.
    """

    WINDOW = 30
    ITERATIONS = 3

    def __init__(self, z, own, velocity):
        self.z = [np.asarray(z, float)]
        self.own = [np.asarray(own, float)]
        self.step = [np.zeros(2)]  # the known displacement into each observation
        self.velocity = np.asarray(velocity, float)
        self.p = self.z[0].copy()
        self.P = 0.0

    def add(self, z, own, velocity, dt: float) -> None:
        self.velocity = np.asarray(velocity, float)
        self.z.append(np.asarray(z, float))
        self.own.append(np.asarray(own, float))
        self.step.append(self.velocity * dt)
        if len(self.z) > self.WINDOW:
            del self.z[0], self.own[0], self.step[0]

    def solve(self, var, walk: float) -> None:
        """Re-run the filter over the stored observations; ``var(distance)`` is an observation's variance."""
        z, own, step = np.array(self.z), np.array(self.own), np.array(self.step)
        d = np.cumsum(step, axis=0) - step[0]  # displacement from the first observation to each
        after = d[-1] - d  # from each observation to the last
        guess = self.p - d[-2] + d  # the previous estimate (at the one before last), moved along the track
        for _ in range(self.ITERATIONS):
            r = var(np.hypot(*(guess - own).T)).tolist()
            gains = [1.0]  # the scalar recursion of the gains; the estimate is linear in the observations
            P = r[0]
            for rk in r[1:]:
                P += walk
                g = P / (P + rk)
                gains.append(g)
                P *= 1.0 - g
            g = np.array(gains)
            keep = np.concatenate([np.cumprod((1.0 - g[1:])[::-1])[::-1], [1.0]])  # prod_{m > k} (1 - g_m)
            p = (g * keep) @ (z + after)  # every observation carried to the last one's time
            guess = p - after
        self.p, self.P, self.weights, self.walk = p, float(P), g * keep, walk
        self.moved = (own[-1] - own) - after  # the pair's known relative displacement from each observation to now

    def std_within(self, var, within: float) -> float:
        """The estimate's error std should the neighbour be within ``within`` now (the filter's weights, kept).

        The estimate is ``sum_k w_k (z_k + after_k)``, linear in the observations. Were the neighbour within
        ``within`` now, it was within ``within + |m_k|`` at observation k, ``m_k`` the pair's relative
        displacement since (known: both robots' velocities are), so that observation's noise has at most
        the variance ``var`` there; the known displacements add ``walk`` per step to every observation
        before them. This holds whatever distances the filter itself assumed.
        """
        w = getattr(self, "weights", np.ones(1))
        moved = getattr(self, "moved", np.zeros((1, 2)))
        total = float(np.sum(w * w * var(within + np.hypot(moved[:, 0], moved[:, 1]))))
        before = np.cumsum(w)[:-1]  # the weight of the observations before each displacement
        return math.sqrt(total + getattr(self, "walk", 0.0) * float(np.sum(before * before)))

    def estimate(self) -> Estimate:
        return Estimate(self.p.copy(), self.velocity.copy(), self.P * np.eye(2), len(self.z))


class Tracker:
    """One robot's estimator of its neighbours' states from its own observations.

    Parameters
    ----------
    estimator : {"none", "kalman"}
        ``none``: each estimate is the latest observation, with covariance ``std^2 I`` (the
        paper); ``kalman``: a constant-velocity Kalman filter per neighbour.
    dt : float
        The time between observations [s] (``kalman``).
    noise, sigma : float
        The noise model: ``sigma`` if nonzero, else ``noise * l^2`` at the distance ``l``
        (the robot uses the estimated distance, or the observed one for a new track).
    reaction_radius : float
        A track starts with an observation within this distance, and is lost when the
        estimate leaves it (then the next observation within it starts a new one).
    v_scale : float
        The standard deviation of a new track's velocity when it is not observed [m/s].
    options : dict, optional
        :data:`TRACKER_OPTIONS`: ``process_noise`` and ``velocity_noise``.
    """

    def __init__(self, estimator: str = "none", *, dt: float = 0.5, noise: float = 0.05, sigma: float = 0.0,
                 reaction_radius: float = math.inf, v_scale: float = 1.0, options: dict | None = None):  # fmt: skip
        self.estimator = check_estimator(estimator)
        self.dt = _validate.real("dt", dt, low=0.0)
        self.noise = _validate.real("noise", noise, low=0.0, strict=False)
        self.sigma = _validate.real("sigma", sigma, low=0.0, strict=False)
        self.reaction_radius = float(reaction_radius)
        if not self.reaction_radius > 0:
            raise ProblemError(f"reaction_radius must be > 0, got {reaction_radius!r}")
        self.v_scale = _validate.real("v_scale", v_scale, low=0.0)
        self.options = check_tracker_options(options)
        self.tracks: dict = {}

    def _vars(self, distance):
        """The observations' variances at these distances (floored, so that exact ones stay invertible)."""
        return np.maximum(noise_std(distance, self.noise, self.sigma) ** 2, 1e-24)

    def _var(self, distance: float) -> float:
        return float(self._vars(distance))

    def observe(self, key, own_position, measured, velocity=None, within: float | None = None) -> Estimate | None:
        """Fuse one observation of neighbour ``key`` made from ``own_position``; its estimate, or None beyond range.

        ``velocity`` is the neighbour's observed velocity over the last interval (the
        paper's robots know each other's previous velocity), or None. ``within`` [m]: also the
        error's std should the neighbour be within this distance now (``Estimate.within_std``):
        what the safety rows need, for only a neighbour that
        near can touch within the step, and under the paper's noise (``sigma = N l^2`` at the TRUE
        distance) an estimate's own std, taken at the estimated distance, is too small when a far
        neighbour's observations happened to land near.
        """
        est = self._observe(key, own_position, measured, velocity)
        if est is not None and within is not None:
            tr = self.tracks.get(key)
            if isinstance(tr, _KnownVelocityTrack):
                est.within_std = tr.std_within(self._vars, float(within))
            elif tr is None:  # estimator "none": one observation
                est.within_std = float(noise_std(within, self.noise, self.sigma))
            else:  # the four-state filter: its own covariance
                est.within_std = est.std
        return est

    def _observe(self, key, own_position, measured, velocity=None) -> Estimate | None:
        own = np.asarray(own_position, dtype=float)
        z = np.asarray(measured, dtype=float)
        v = None if velocity is None else np.asarray(velocity, dtype=float)
        d_obs = float(np.hypot(*(z - own)))
        if self.estimator == "none":
            self.tracks.pop(key, None)
            if d_obs > self.reaction_radius:
                return None
            s = float(noise_std(d_obs, self.noise, self.sigma))
            return Estimate(z.copy(), v, max(s * s, 1e-24) * np.eye(2), 1, s)
        o = self.options
        tr = self.tracks.get(key)
        if tr is not None and (v is None) != isinstance(tr, _Track):
            tr = None  # the velocity stopped (or started) being observed: a new track
        if tr is not None:
            if v is None:
                tr.predict(self.dt, o["process_noise"])
                tr.update(z, self._var(float(np.hypot(*(tr.x[:2] - own)))))
            else:
                tr.add(z, own, v, self.dt)
                walk = (o["velocity_noise"] * self.dt) ** 2 + o["process_noise"] * self.dt**3 / 3
                tr.solve(self._vars, walk)
            if float(np.hypot(*(tr.estimate().position - own))) > self.reaction_radius:  # the track is lost
                tr = None
        if tr is None:
            self.tracks.pop(key, None)
            if d_obs > self.reaction_radius:
                return None
            tr = _Track(z, self._var(d_obs), self.v_scale) if v is None else _KnownVelocityTrack(z, own, v)
            if v is not None:
                tr.P = self._var(d_obs)
            self.tracks[key] = tr
        return tr.estimate()

    def forget(self, keep=()) -> None:
        """Drop every track but those of ``keep`` (the neighbours not observed this step are lost)."""
        keep = set(keep)
        for key in [k for k in self.tracks if k not in keep]:
            del self.tracks[key]


def quantile(epsilon: float) -> float:
    """``z_(1-eps)``: the standard normal quantile of ``1 - epsilon``."""
    return float(NormalDist().inv_cdf(1.0 - epsilon))


def risk_extra(cov, epsilon: float) -> float:
    """The radius to add to the combined radius so that the chosen relative velocity is in the true CVO w.p. <= eps.

    ``z_(1-eps) sqrt(lambda_max(cov))``: for any relative velocity ``w`` outside the cone
    built on the estimate ``p_hat`` with the inflated radius, a half-plane separates
    ``p_hat`` from the set of positions ``p`` whose cone holds ``w`` (a capsule around
    ``w``'s ray, convex), at a distance of at least the inflation; the Gaussian ``p`` crosses
    it with probability at most ``1 - Phi(z) = eps`` (``formulations/perception.md`` §3).
    """
    if not epsilon:
        return 0.0
    lam = float(np.linalg.eigvalsh(np.asarray(cov, dtype=float))[-1])
    return quantile(epsilon) * math.sqrt(max(0.0, lam))


def safety_extra(est: Estimate, margin: float = 0.0, risk: float = 0.0) -> float:
    """The radius a robot adds to the pair's combined radius: ``(margin + z_(1-risk)) std`` (:func:`risk_extra`)."""
    if not (margin or risk):
        return 0.0
    std = est.std
    return (margin * std if margin else 0.0) + (quantile(risk) * std if risk else 0.0)


def disc_quantile(epsilon: float) -> float:
    """``sqrt(2 ln(2 / eps))``: a 2-D Gaussian error lies beyond this many standard deviations w.p. at most ``eps/2``.

    For ``e ~ N(0, S)``, ``Pr[|e| > k sqrt(lambda_max(S))] <= Pr[e' S^-1 e > k^2] = exp(-k^2 / 2)`` (the
    chi-square law with two degrees of freedom), which is ``eps / 2`` at this ``k``: each of the
    pair's two estimates gets half of the pair's risk.
    """
    return math.sqrt(2.0 * math.log(2.0 / epsilon))


def error_bound(est: Estimate, margin: float = 0.0, risk: float = 0.0) -> float:
    """The radius round the estimate that holds the neighbour's true position, as the safety rows take it [m].

    ``(margin + disc_quantile(risk)) std``: with ``risk = eps`` the truth lies within it with probability at
    least ``1 - eps/2`` (:func:`disc_quantile`), so the chance form of the safety theorem
    (``formulations/decentralised.md``) bounds the pair's contact probability over the step by ``eps``.
    ``std`` is the estimate's ``within_std`` where it was asked for (the error should the neighbour be near
    enough to touch within the step: the only case the rows must cover), else its own.
    """
    if not (margin or risk):
        return 0.0
    std = est.std if est.within_std is None else max(est.within_std, 0.0)
    return (margin * std if margin else 0.0) + (disc_quantile(risk) * std if risk else 0.0)


__all__ = ["ESTIMATORS", "RISK_MAX", "Estimate", "Tracker", "check_estimator", "check_risk", "disc_quantile",
           "error_bound", "noise_std", "quantile", "risk_extra", "safety_extra"]  # fmt: skip
