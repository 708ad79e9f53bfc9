"""Perception: each robot's estimates of its neighbours, and the risk-bounded safety margin.

``formulations/perception.md`` derives both; tests: ``tests/test_estimation.py``.

- :class:`Tracker` is one robot's estimator of its neighbours' states from its own
  observations. ``estimator="none"`` passes each observation through (the paper: the
  latest noisy sample, with its noise as covariance); ``"kalman"`` runs a
  constant-velocity Kalman filter per neighbour, whose measurement noise comes from the
  noise model at the estimated distance, with track start and loss at the reaction radius.
- :func:`safety_extra` turns an estimate into the radius the deciding robot adds to the
  pair's combined radius: ``kappa * std`` (the fixed margin of ``kappa`` standard deviations) plus the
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
from ..options import Option, check_all, nonnegative, positive
from ..pair.encounter import TIME_STEP

#: The risk of each pair's contact per step under noisy perception, unless given (the chance constraint of
#: ``formulations/decentralised.md``): the simulators' and the Controller's default.
DEFAULT_RISK = 0.01
#: The estimators: ``"none"`` (the paper) and ``"kalman"``.
ESTIMATORS = ("none", "kalman")

#: The tracker's options, their defaults and what they may be.
TRACKER_OPTIONS = {
    "process_noise": Option(0.01, nonnegative, "q: the spectral density of the white acceleration [m^2/s^3]",
                            "a number >= 0"),
    "velocity_noise": Option(1e-3, positive, "the standard deviation of an observed velocity [m/s]", "a number > 0"),
}  # fmt: skip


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
                           f"z_(1-risk) <= 0 would shrink the radius), got {_validate.show(risk)}")  # fmt: skip
    return r


def check_estimator(estimator) -> str:
    """``estimator`` as one of :data:`ESTIMATORS`, or raise :class:`ProblemError`."""
    if not isinstance(estimator, str) or estimator not in ESTIMATORS:
        raise ProblemError(f"unknown estimator {estimator!r}; estimators: {', '.join(ESTIMATORS)}")
    return estimator


def check_tracker_options(options: dict | None) -> dict:
    """The tracker's options with defaults filled in; unknown or bad ones raise :class:`ProblemError`."""
    return check_all(dict(options or {}), TRACKER_OPTIONS, "the estimator (estimator_options)")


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


@dataclass
class Estimates:
    """What a robot believes about many neighbours at once (:meth:`Tracker.observe_many`), as arrays.

    Row ``t`` is the estimate of the ``t``-th neighbour asked for, where ``seen[t]``; elsewhere (the neighbour
    beyond range, no track kept) the positions, covariances and stds are NaN.
    """

    seen: np.ndarray  # (m,) bool: an estimate (False: what Tracker.observe returns as None)
    position: np.ndarray  # (m, 2) the estimated positions
    velocity: np.ndarray | None  # (m, 2) the estimated velocities (NaN, or None: not estimated)
    cov: np.ndarray  # (m, 2, 2) the positions' covariances
    measurements: np.ndarray  # (m,) int: the observations fused into each (0: none)
    std: np.ndarray  # (m,) each estimate's Estimate.std
    within_std: np.ndarray | None = None  # (m,) each Estimate.within_std, where it was asked for
    items: list | None = None  # the Estimate objects themselves, when they were made one by one

    @classmethod
    def of(cls, items: list) -> Estimates:
        """The estimates of a list of :class:`Estimate` (None: not seen)."""
        m = len(items)
        seen = np.array([e is not None for e in items], dtype=bool)
        pos, cov, std = np.full((m, 2), np.nan), np.full((m, 2, 2), np.nan), np.full(m, np.nan)
        vel, n = np.full((m, 2), np.nan), np.zeros(m, dtype=np.int64)
        asked = any(e is not None and e.within_std is not None for e in items)
        within = np.full(m, np.nan) if asked else None
        for t, e in enumerate(items):
            if e is None:
                continue
            pos[t], cov[t], std[t], n[t] = e.position, e.cov, e.std, e.measurements
            if e.velocity is not None:
                vel[t] = e.velocity
            if asked and e.within_std is not None:
                within[t] = e.within_std
        return cls(seen, pos, vel, cov, n, std, within, list(items))

    def __len__(self) -> int:
        return len(self.seen)

    def __getitem__(self, t: int) -> Estimate | None:
        """The estimate of the ``t``-th neighbour, or None where not seen."""
        if self.items is not None:
            return self.items[t]
        if not self.seen[t]:
            return None
        return Estimate(self.position[t].copy(), None if self.velocity is None else self.velocity[t].copy(),
                        self.cov[t].copy(), int(self.measurements[t]),
                        within_std=None if self.within_std is None else float(self.within_std[t]))  # fmt: skip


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


_EYE = np.eye(2)


class _Windows:
    """The known-velocity tracks of one :class:`Tracker`, in arrays: one row (slot) per track.

    ``win[s, :count[s]]`` is track ``s``'s window, oldest first, each observation as ``(zx, zy, ox, oy, sx,
    sy)``: the observed position, the observer's position and the known displacement into it (the observed
    velocity times ``dt``); ``est[s]`` its estimate ``(px, py, P)`` and its latest observed velocity ``(vx, vy)``.
    The compiled kernel (:mod:`cca_opt.fleet._track_kernel`) updates them in place.
    """

    def __init__(self, window: int, capacity: int = 8):
        self.win = np.zeros((capacity, window, 6))
        self.count = np.zeros(capacity, dtype=np.int64)
        self.est = np.zeros((capacity, 5))
        self.free = list(range(capacity - 1, -1, -1))

    def take(self) -> int:
        """A free slot without observations (the arrays doubled when none is left)."""
        if not self.free:
            cap = len(self.count)
            self.win = np.concatenate([self.win, np.zeros_like(self.win)])
            self.count = np.concatenate([self.count, np.zeros_like(self.count)])
            self.est = np.concatenate([self.est, np.zeros_like(self.est)])
            self.free = list(range(2 * cap - 1, cap - 1, -1))
        slot = self.free.pop()
        self.count[slot] = 0
        return slot

    def give(self, slot: int) -> None:
        """Free ``slot``."""
        self.count[slot] = 0
        self.free.append(slot)


class _KnownVelocityTrack:
    """The constant-velocity filter when the neighbour's velocity over each interval is observed.

    The position then moves by the known ``v dt`` plus a random walk of variance ``w`` per
    step (the velocity's observation error and the process noise); with isotropic noise
    the covariance stays ``P I``, and the filter is a scalar recursion. Because the
    observation's variance depends on the distance at which it was made, the filter is
    re-run over the track's observations (at most :data:`WINDOW`) with each variance
    evaluated at the current estimate of that past position (``ITERATIONS`` passes): the
    early, far and noisy observations are then weighted by their true worth.

    ``within_std``: the estimate is ``sum_k w_k (z_k + after_k)``, linear in the observations (``after_k`` the
    known displacement from observation k to the last). Were the neighbour within ``within`` now, it was within
    ``within + |m_k|`` at observation k, ``m_k`` the pair's relative displacement since (known: both robots'
    velocities are), so that observation's noise has at most the variance there; the known displacements add
    ``walk`` per step to every observation before them. This holds whatever distances the filter itself assumed.

    The track is its slot in the tracker's :class:`_Windows`; the recursion, the track's loss and
    ``within_std`` are compiled (:func:`cca_opt.fleet._track_kernel.observe_known`).
    """

    WINDOW = 30
    ITERATIONS = 3
    __slots__ = ("windows", "slot")

    def __init__(self, windows: _Windows, slot: int):
        self.windows, self.slot = windows, slot

    def estimate(self) -> Estimate:
        """The track's estimate."""
        w, s = self.windows, self.slot
        return Estimate(w.est[s, :2].copy(), w.est[s, 3:].copy(), float(w.est[s, 2]) * np.eye(2), int(w.count[s]))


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

    def __init__(self, estimator: str = "none", *, dt: float = TIME_STEP, noise: float = 0.05, sigma: float = 0.0,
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
        self._windows: _Windows | None = None  # the known-velocity tracks' arrays, made with the first

    def _vars(self, distance):
        """The observations' variances at these distances (floored, so that exact ones stay invertible)."""
        return np.maximum(noise_std(distance, self.noise, self.sigma) ** 2, 1e-24)

    def _var(self, distance: float) -> float:
        return float(self._vars(distance))

    @property
    def walk(self) -> float:
        """The known-velocity track's random walk per step: ``(velocity_noise dt)^2 + q dt^3 / 3``."""
        o = self.options
        return (o["velocity_noise"] * self.dt) ** 2 + o["process_noise"] * self.dt**3 / 3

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
        if self.estimator == "kalman" and velocity is not None:  # the known-velocity filter: compiled
            return self.observe_many([key], own_position, [measured], [velocity],
                                     None if within is None else [within])[0]  # fmt: skip
        est = self._observe(key, own_position, measured, velocity)
        if est is not None and within is not None:
            if self.tracks.get(key) is None:  # estimator "none": one observation
                est.within_std = float(noise_std(within, self.noise, self.sigma))
            else:  # the four-state filter: its own covariance
                est.within_std = est.std
        return est

    def observe_many(self, keys, own_position, measured, velocities=None, within=None) -> Estimates:
        """Fuse one observation of each neighbour of ``keys``, all made from ``own_position``: as :meth:`observe`.

        The known-velocity filter (``kalman`` with ``velocities``) runs every track in one compiled call;
        otherwise each key goes through :meth:`observe` in turn.

        Parameters
        ----------
        keys : sequence
            The neighbours.
        own_position : (2,) array_like
            Where the observing robot is.
        measured : (m, 2) array_like
            The observed positions.
        velocities : (m, 2) array_like, optional
            The neighbours' observed velocities over the last interval (None: none observed; a mix of
            observed and unobserved ones goes through :meth:`observe`, one at a time).
        within : (m,) array_like, optional
            Also each error's std should the neighbour be within this distance now (``within_std``).

        Returns
        -------
        Estimates
            The estimates, ``seen`` False where :meth:`observe` would return None.
        """
        keys = list(keys)
        m = len(keys)
        z = np.array(measured, dtype=float).reshape(m, 2)
        if self.estimator != "kalman" or velocities is None:
            vs = [None] * m if velocities is None else np.array(velocities, dtype=float).reshape(m, 2)
            ws = [None] * m if within is None else np.asarray(within, dtype=float).reshape(m).tolist()
            return Estimates.of([self.observe(key, own_position, z[t], vs[t], ws[t]) for t, key in enumerate(keys)])
        from ._track_kernel import observe_known

        own = np.array(own_position, dtype=float).reshape(2)
        v = np.array(velocities, dtype=float).reshape(m, 2)
        wn = np.full(m, np.nan) if within is None else np.array(within, dtype=float).reshape(m)
        if self._windows is None:
            self._windows = _Windows(_KnownVelocityTrack.WINDOW)
        pool, tracks = self._windows, self.tracks
        get, known = tracks.get, _KnownVelocityTrack
        slots = np.array([tr.slot if (tr := get(key)).__class__ is known else self._known(key).slot for key in keys],
                         dtype=np.int64)  # fmt: skip
        out, n = np.empty((m, 4)), np.empty(m, dtype=np.int64)
        observe_known(slots, z, own, v, wn, self.dt, self.walk, self.noise, self.sigma, self.reaction_radius,
                      _KnownVelocityTrack.ITERATIONS, pool.win, pool.count, pool.est, out, n)  # fmt: skip
        seen = n > 0
        if not seen.all():
            for t in np.flatnonzero(~seen).tolist():  # beyond the radius, and no track kept
                if pool.count[slots[t]] == 0:
                    self._drop(keys[t])
        var = out[:, 2]
        return Estimates(seen, out[:, :2], v, var[:, None, None] * _EYE, n, np.sqrt(var),
                         None if within is None else out[:, 3])  # fmt: skip

    def _known(self, key) -> _KnownVelocityTrack:
        """The known-velocity track of ``key``, a new one (without observations) if it has none."""
        tr = self.tracks.get(key)
        if tr.__class__ is not _KnownVelocityTrack:
            self._drop(key)
            pool = self._windows
            tr = self.tracks[key] = _KnownVelocityTrack(pool, pool.take())
        return tr

    def _drop(self, key) -> None:
        """Lose the track of ``key`` (if any)."""
        tr = self.tracks.pop(key, None)
        if tr.__class__ is _KnownVelocityTrack:
            tr.windows.give(tr.slot)
            tr.windows = None

    def _observe(self, key, own_position, measured, velocity=None) -> Estimate | None:
        """:meth:`observe` without ``within``, for the estimator ``none`` and the four-state filter."""
        own = np.asarray(own_position, dtype=float)
        z = np.asarray(measured, dtype=float)
        v = None if velocity is None else np.asarray(velocity, dtype=float)
        d_obs = float(np.hypot(*(z - own)))
        if self.estimator == "none":
            self._drop(key)
            if d_obs > self.reaction_radius:
                return None
            s = float(noise_std(d_obs, self.noise, self.sigma))
            return Estimate(z.copy(), v, max(s * s, 1e-24) * np.eye(2), 1, s)
        tr = self.tracks.get(key)
        if not isinstance(tr, _Track):
            tr = None  # the velocity stopped being observed: a new track
        if tr is not None:
            tr.predict(self.dt, self.options["process_noise"])
            tr.update(z, self._var(float(np.hypot(*(tr.x[:2] - own)))))
            if float(np.hypot(*(tr.estimate().position - own))) > self.reaction_radius:  # the track is lost
                tr = None
        if tr is None:
            self._drop(key)
            if d_obs > self.reaction_radius:
                return None
            tr = self.tracks[key] = _Track(z, self._var(d_obs), self.v_scale)
        return tr.estimate()

    def estimate(self, keys, own_position, measured, velocities=None, within=None, kappa: float = 0.0,
                 risk: float = 0.0, disc: bool = True) -> tuple[Estimates, np.ndarray]:
        """One step of a robot's perception: ``(estimates, radii)``.

        Fuse the observations of ``keys`` (:meth:`observe_many`), lose the tracks not observed now, and take the
        radius added for each estimate.

        The radius is :func:`error_bounds` (``disc``: the disc round the estimate that holds the truth, as the
        decision's safety rows take it) or :func:`safety_extras` (the cone inflation of the pair's programs), with
        ``kappa`` and ``risk``; NaN where not seen. The one perception of the fleet simulator's robots
        (:class:`cca_opt.sim.simulate_fleet.Perception`) and of a :class:`cca_opt.fleet.controller.Controller`.
        """
        est = self.observe_many(keys, own_position, measured, velocities, within)
        radii = (error_bounds if disc else safety_extras)(est, kappa, risk)
        seen = np.flatnonzero(est.seen)
        if len(self.tracks) > len(seen):  # a neighbour tracked but not observed now is lost
            keys = list(keys)
            self.forget([keys[t] for t in seen.tolist()])
        return est, radii

    def forget(self, keep=()) -> None:
        """Drop every track but those of ``keep`` (the neighbours not observed this step are lost)."""
        keep = set(keep)
        for key in [k for k in self.tracks if k not in keep]:
            self._drop(key)


def touch_distance(radius_sum, speed_sum, dt: float, periods: float = 0.0):
    """The farthest two robots can be and still touch within a step whose observations are ``periods`` old [m].

    ``radius_sum + speed_sum dt (1 + periods)``: only a neighbour that near needs its error bounded
    (:meth:`Tracker.observe`'s ``within``).
    """
    return radius_sum + speed_sum * dt * (1 + periods)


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


def safety_extra(est: Estimate, kappa: float = 0.0, risk: float = 0.0) -> float:
    """The radius a robot adds to the pair's combined radius: ``(kappa + z_(1-risk)) std`` (:func:`risk_extra`)."""
    if not (kappa or risk):
        return 0.0
    std = est.std
    return (kappa * std if kappa else 0.0) + (quantile(risk) * std if risk else 0.0)


def safety_extras(est: Estimates, kappa: float = 0.0, risk: float = 0.0) -> np.ndarray:
    """:func:`safety_extra` of every estimate of ``est`` at once (NaN where not seen)."""
    if not (kappa or risk):
        return np.zeros(len(est))
    return (kappa * est.std if kappa else 0.0) + (quantile(risk) * est.std if risk else 0.0)


def disc_quantile(epsilon: float) -> float:
    """``sqrt(2 ln(2 / eps))``: a 2-D Gaussian error lies beyond this many standard deviations w.p. at most ``eps/2``.

    For ``e ~ N(0, S)``, ``Pr[|e| > k sqrt(lambda_max(S))] <= Pr[e' S^-1 e > k^2] = exp(-k^2 / 2)`` (the
    chi-square law with two degrees of freedom), which is ``eps / 2`` at this ``k``: each of the
    pair's two estimates gets half of the pair's risk.
    """
    return math.sqrt(2.0 * math.log(2.0 / epsilon))


def error_bound(est: Estimate, kappa: float = 0.0, risk: float = 0.0) -> float:
    """The radius round the estimate that holds the neighbour's true position, as the safety rows take it [m].

    ``(kappa + disc_quantile(risk)) std``: with ``risk = eps`` the truth lies within it with probability at
    least ``1 - eps/2`` (:func:`disc_quantile`), so the chance form of the safety theorem
    (``formulations/decentralised.md``) bounds the pair's contact probability over the step by ``eps``.
    ``std`` is the estimate's ``within_std`` where it was asked for (the error should the neighbour be near
    enough to touch within the step: the only case the rows must cover), else its own.
    """
    if not (kappa or risk):
        return 0.0
    std = est.std if est.within_std is None else max(est.within_std, 0.0)
    return (kappa * std if kappa else 0.0) + (disc_quantile(risk) * std if risk else 0.0)


def error_bounds(est: Estimates, kappa: float = 0.0, risk: float = 0.0) -> np.ndarray:
    """:func:`error_bound` of every estimate of ``est`` at once (NaN where not seen)."""
    if not (kappa or risk):
        return np.zeros(len(est))
    std = est.std if est.within_std is None else np.maximum(est.within_std, 0.0)
    return (kappa * std if kappa else 0.0) + (disc_quantile(risk) * std if risk else 0.0)


__all__ = ["ESTIMATORS", "RISK_MAX", "Estimate", "Estimates", "Tracker", "check_estimator", "check_risk",
           "disc_quantile", "error_bound", "error_bounds", "noise_std", "quantile", "risk_extra", "safety_extra",
           "safety_extras", "touch_distance"]  # fmt: skip
