"""Differential-drive robots: the decision on a point ahead of each robot (``formulations/unicycle.md``).

A unicycle at ``p`` with heading ``theta`` moves as ``p' = v e(theta)``, ``theta' = omega``; the point
``q = p + l e(theta)`` a distance ``l`` ahead moves as ``q' = v e(theta) + l omega e_perp(theta)``
(the Robotarium's near-identity map, ``create_si_to_uni_mapping``). Held over a step, constant
``(v, omega)`` turn ``q'`` at the rate ``omega``, so ``q`` runs along a circular arc. The command that
takes ``q`` exactly to ``q + V dt`` at the end of the step (:func:`wheel_commands`) is closed-form:
with ``beta`` the angle of ``V`` from the heading and ``c = |V| dt``,

    x = atan2(c sin beta, 2 l + c cos beta),   omega = 2 x / dt,   v = |V| cos(beta - x) / sinc(x),

and ``q``'s arc then stays within the sagitta ``delta = (c / 2) tan(x / 2)`` of the straight chord,
``|x| <= asin(c / (2 l))``. The robot's centre is ``l`` behind ``q``. So the decision runs on the
points, each radius grown by ``l + delta`` and each speed limit cut to the ``Vmax'`` whose commands
keep ``|v| <= Vmax`` and ``|omega| <= omega_max`` (:func:`point_limits`): its theorem keeps the grown
discs round the straight chords apart, the true discs on their arcs with them, and the points end
each step where the decision put them, so the next step starts from a state it covers.
Tests: ``tests/test_unicycle.py``.
"""

from __future__ import annotations

import numpy as np

from .. import _validate
from ..pair.geometry import nan_to_zero, unit


def _sinc(x):
    x = np.asarray(x, dtype=float)
    return np.where(np.abs(x) > 1e-8, np.sin(x) / np.where(np.abs(x) > 1e-8, x, 1.0), 1.0 - x * x / 6.0)


def control_points(positions, headings, look_ahead):
    """The points ``q = p + l e(theta)`` a distance ``l`` ahead of each robot."""
    h = np.asarray(headings, dtype=float)
    return np.asarray(positions, dtype=float) + np.asarray(look_ahead, dtype=float)[:, None] * unit(h)


def sagitta(speed, look_ahead, dt):
    """The largest distance of the point's arc from its chord over a step at point speed ``speed``."""
    c = np.asarray(speed, dtype=float) * dt
    x = np.arcsin(np.minimum(c / (2.0 * np.asarray(look_ahead, dtype=float)), 1.0))
    return 0.5 * c * np.tan(0.5 * x)


def point_limits(v_max, look_ahead, omega_max, dt):
    """The point's speed limit ``Vmax'``: the largest whose commands keep ``|v| <= Vmax``, ``|omega| <= omega_max``.

    At point speed ``s`` the commands reach ``|omega| = 2 x / dt`` and ``|v| <= s / sinc(x)``, ``x = asin(s dt / 2 l)``
    at most, both increasing in ``s``; ``Vmax'`` is found by bisection, below ``2 l / dt``.
    """
    v_max, ahead, w = (np.atleast_1d(np.asarray(a, dtype=float)) for a in (v_max, look_ahead, omega_max))
    v_max, ahead, w = np.broadcast_arrays(v_max, ahead, w)
    lo, hi = np.zeros_like(v_max), np.minimum(v_max, 2.0 * ahead / dt * (1 - 1e-12))
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        x = np.arcsin(np.minimum(mid * dt / (2.0 * ahead), 1.0))
        ok = (mid / _sinc(x) <= v_max) & (2.0 * x / dt <= w)
        lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
    return lo


def grown_radius(radius, v_point, look_ahead, dt):
    """The radius the decision gives a unicycle's point: ``R + l + delta`` (the sagitta at ``Vmax'``)."""
    return np.asarray(radius, dtype=float) + np.asarray(look_ahead, dtype=float) + sagitta(v_point, look_ahead, dt)


def wheel_commands(velocity, headings, look_ahead, dt):
    """``(v, omega)`` of each robot that take its point exactly to ``q + V dt`` at the end of the step."""
    vel = np.asarray(velocity, dtype=float)
    h = np.asarray(headings, dtype=float)
    s = np.hypot(vel[:, 0], vel[:, 1])
    beta = np.arctan2(vel[:, 1], vel[:, 0]) - h
    c = s * dt
    x = np.arctan2(c * np.sin(beta), 2.0 * np.asarray(look_ahead, dtype=float) + c * np.cos(beta))
    return s * np.cos(beta - x) / _sinc(x), 2.0 * x / dt


def point_velocity(v, omega, headings, look_ahead):
    """The point's velocity ``v e(theta) + l omega e_perp(theta)`` at the start of a step."""
    h = np.asarray(headings, dtype=float)
    c, s = np.cos(h), np.sin(h)
    lw = np.asarray(look_ahead, dtype=float) * np.asarray(omega, dtype=float)
    return np.stack([v * c - lw * s, v * s + lw * c], axis=1)


def integrate(positions, headings, v, omega, t):
    """Each unicycle's exact pose after ``t`` at constant ``(v, omega)``: an arc (a segment when ``omega = 0``)."""
    p, h = np.asarray(positions, dtype=float), np.asarray(headings, dtype=float)
    v, w, t = np.asarray(v, dtype=float), np.asarray(omega, dtype=float), np.asarray(t, dtype=float)
    h1 = h + w * t
    turning = np.abs(w * t) > 1e-12
    safe_w = np.where(turning, w, 1.0)
    dx = np.where(turning, v / safe_w * (np.sin(h1) - np.sin(h)), v * t * np.cos(h))
    dy = np.where(turning, -v / safe_w * (np.cos(h1) - np.cos(h)), v * t * np.sin(h))
    return p + np.stack([dx, dy], axis=-1), h1


#: The instants (less one) at which the contact judges sample a unicycle's arc over a step.
ARC_SAMPLES = 32


def arc_distances(p, h, v, w, i, j, dt, samples: int = ARC_SAMPLES):
    """Certified lower bounds on the least centre distance of the pairs ``(i, j)`` over a step on their arcs.

    The centres are sampled at ``samples + 1`` instants; between two samples each moves at most
    ``|v| dt / samples`` along its arc, so the least distance is at least the least sampled one
    less ``(|v_i| + |v_j|) dt / (2 samples)``.
    """
    t = np.linspace(0.0, dt, samples + 1)[:, None]
    pos, _ = integrate(p[None], h[None], v[None], w[None], t)  # (S, N, 2)
    d = np.hypot(*(pos[:, j] - pos[:, i]).transpose(2, 0, 1)).min(axis=0)
    return d - (np.abs(v[i]) + np.abs(v[j])) * dt / (2 * samples)


def arc_obstacle_distances(obstacle, p, h, v, w, dt, samples: int = ARC_SAMPLES):
    """Certified lower bounds on each centre's least distance to ``obstacle`` over a step on its arc.

    Arrays of any shape ``(...)`` (positions ``(..., 2)``). The arc is cut into ``samples`` chords at the
    instants of :func:`arc_distances`; each sub-arc, of length ``|v| dt / S`` turning ``|w| dt / S``, lies
    within its sagitta ``|v| |w| (dt / S)^2 / 8`` of its chord, so the least distance is at least the least
    chord's distance (exact, :meth:`~cca_opt.fleet.obstacles.Obstacle.path_distance`) less that sagitta.
    """
    shape = np.shape(h)
    a = integrate(p, h, v, w, 0.0)[0].reshape(-1, 2)
    gap = np.full(a.shape[0], np.inf)
    for s in range(1, samples + 1):
        b = integrate(p, h, v, w, dt * s / samples)[0].reshape(-1, 2)
        gap = np.minimum(gap, obstacle.path_distance(a, b))
        a = b
    sag = np.abs(v) * np.abs(w) * (dt / samples) ** 2 / 8
    return gap.reshape(shape) - sag


def as_points(fleet, dt, home_points: bool = False):
    """The unicycle fleet as the holonomic fleet of its points: the decision's view of it.

    Positions ``q``, radii ``R + l + delta``, speed limits ``Vmax'`` (``formulations/unicycle.md``).
    ``home_points``: a robot whose centre is within its ``arrival`` distance of its goal is home, its point's goal
    where the point is (the intent only): the points' grown discs need not fit at the goals all at once (the
    Robotarium's 24 goals are 0.236 m apart, the grown discs 0.27 m), and a robot home makes way (the right of way).
    """
    v_point = point_limits(fleet.v_max, fleet.look_ahead, fleet.omega_max, dt)
    q = control_points(fleet.positions, fleet.headings, fleet.look_ahead)
    vel = fleet.velocities
    speed = np.hypot(vel[:, 0], vel[:, 1])
    cap = np.broadcast_to(v_point, speed.shape)
    scale = np.divide(cap, speed, out=np.ones_like(speed), where=speed > cap)
    vel = vel * scale[:, None]  # within the point's limit
    way = None if fleet.waypoints is None else fleet.waypoints
    extra = {}
    if home_points and fleet.goals is not None:  # a centre within its arrival distance is home: its point stays
        there = np.hypot(*nan_to_zero(fleet.goals - fleet.positions).T) <= fleet.arrival
        if there.any():
            g = np.array(fleet.goals)
            g[there] = q[there]
            extra["goals"] = g
    grown = grown_radius(fleet.radius, v_point, fleet.look_ahead, dt)
    return fleet.replace(**extra, positions=q, velocities=vel, radius=grown, v_max=v_point, waypoints=way,
                         kinematics="holonomic", headings=None, look_ahead=None, omega_max=None,
                         pref_speed=np.minimum(fleet.pref_speed, v_point))  # fmt: skip


#: How a robot executes wheel commands ``(v, omega)`` held over a step: exactly, along an arc (a real robot), or
#: by one Euler step (``p += v dt e(theta)``, then ``theta += omega dt``: IR-SIM's ``differential_kinematics``).
INTEGRATIONS = ("arc", "euler")


def default_look_ahead(v_max, omega_max):
    """The :class:`~cca_opt.Controller`'s look-ahead: ``v_max / omega_max``.

    The least distance at which the point's sideways speed ``l omega_max`` reaches the robot's
    speed limit: the point can then move at nearly the robot's full speed in every direction
    (:func:`point_limits`: 0.998 ``v_max`` at 1 m/s, 2 rad/s and 0.1 s), and no farther ahead,
    since every metre of look-ahead widens the robot's disc in the decision by as much.
    """
    return np.asarray(v_max, dtype=float) / np.asarray(omega_max, dtype=float)


def euler_point_limits(v_max, look_ahead, omega_max, dt):
    """The point's speed limit when the commands are executed by one Euler step (:func:`euler_wheel_commands`).

    ``min(Vmax, l sin(min(omega_max dt, pi / 2)) / dt, l / (2 dt))``: at point speed ``s`` the turn
    is ``asin(s dt sin(beta) / l)``, within ``omega_max dt`` when ``s dt <= l sin(omega_max dt)``, and
    ``|v| <= s`` when ``s dt <= l / 2`` (then ``1 - cos(phi) <= (s dt sin(beta) / l)^2`` keeps the
    forward speed below ``s (cos(beta) + sin(beta)^2 / 2) <= s``).
    """
    v_max, ahead, w = (np.atleast_1d(np.asarray(a, dtype=float)) for a in (v_max, look_ahead, omega_max))
    return np.minimum(np.minimum(v_max, ahead * np.sin(np.minimum(w * dt, 0.5 * np.pi)) / dt), 0.5 * ahead / dt)


def euler_wheel_commands(velocity, headings, look_ahead, dt):
    """``(v, omega)`` of each robot that take its point exactly to ``q + V dt`` by one Euler step.

    The step moves the centre by ``v dt e(theta)`` and turns it by ``phi = omega dt``, so the point
    moves by ``(v dt + l (cos(phi) - 1)) e(theta) + l sin(phi) e_perp(theta)``; with ``(dx, dy)`` the
    target displacement in the robot's frame, ``phi = asin(dy / l)`` and ``v = (dx + l (1 - cos(phi))) / dt``.
    """
    vel = np.asarray(velocity, dtype=float)
    h = np.asarray(headings, dtype=float)
    ahead = np.asarray(look_ahead, dtype=float)
    c, s = np.cos(h), np.sin(h)
    dx = (vel[:, 0] * c + vel[:, 1] * s) * dt
    dy = (-vel[:, 0] * s + vel[:, 1] * c) * dt
    phi = np.arcsin(np.clip(dy / ahead, -1.0, 1.0))
    return (dx + ahead * (1.0 - np.cos(phi))) / dt, phi / dt


def integrate_euler(positions, headings, v, omega, t):
    """Each unicycle's pose after one Euler step of ``t``: ``p + v t e(theta)``, ``theta + omega t``."""
    p, h = np.asarray(positions, dtype=float), np.asarray(headings, dtype=float)
    v, w = np.asarray(v, dtype=float), np.asarray(omega, dtype=float)
    return p + (v * t)[..., None] * unit(h), h + w * t


def check_unicycle(headings, look_ahead, omega_max, n: int) -> list[np.ndarray]:
    """Headings (finite), ``look_ahead`` and ``omega_max`` (> 0), each one or one per robot, as arrays of ``n``.

    Read-only, checked as every per-robot field is (:func:`cca_opt._validate.per_robot`).
    """
    return [_validate.per_robot("headings", headings, n), _validate.per_robot("look_ahead", look_ahead, n, low=0.0),
            _validate.per_robot("omega_max", omega_max, n, low=0.0)]  # fmt: skip


__all__ = [
    "ARC_SAMPLES",
    "INTEGRATIONS",
    "arc_distances",
    "arc_obstacle_distances",
    "check_unicycle",
    "control_points",
    "default_look_ahead",
    "euler_point_limits",
    "euler_wheel_commands",
    "grown_radius",
    "integrate",
    "integrate_euler",
    "point_limits",
    "point_velocity",
    "sagitta",
    "wheel_commands",
]
