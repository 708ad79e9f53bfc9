"""The compiled kernel of the known-velocity tracker (:class:`cca_opt.fleet.estimation.Tracker`), loaded on first use.

One call fuses one observation into each of many tracks of one robot: it adds the observation to the
track's window, re-runs the re-weighted scalar recursion over the window (``formulations/perception.md``
§2), tests the track's loss at the reaction radius, starts a new track where there is none, and computes
the error's std should the neighbour be within a distance now (``Estimate.within_std``). The arithmetic is
that of the plain form it replaces, operation for operation, but for the order of two sums (the estimate's
and the std's): the results agree to rounding.

It ships compiled (:mod:`cca_opt._jit`: after an edit here, ``python -m cca_opt._jit``); where that does not
load, numba compiles it on the first call and caches the machine code on disk, next to this file.
"""

import math

import numpy as np
from numba import types

from .._jit import kernel

_F, _I = types.float64, types.int64
_F1, _F2, _F3, _I1 = types.float64[::1], types.float64[:, ::1], types.float64[:, :, ::1], types.int64[::1]

#: The observation's variance is floored at this, so that exact observations stay invertible.
VAR_FLOOR = 1e-24


@kernel()
def _var2(square, noise, sigma):
    """The observation's variance at the distance whose square is ``square``: ``sigma^2``, or ``(noise l^2)^2``.

    Floored at :data:`VAR_FLOOR` (NaN stays NaN).
    """
    s = sigma if sigma != 0.0 else noise * square
    v = s * s
    return VAR_FLOOR if v < VAR_FLOOR else v


@kernel(types.none(_I1, _F2, _F1, _F2, _F1, _F, _F, _F, _F, _F, _I, _F3, _I1, _F2, _F2, _I1))
def observe_known(slots, z, own, vel, within, dt, walk, noise, sigma, radius, iterations, win, count, est, out,
                  out_n):  # fmt: skip
    """Fuse observation ``z[t]`` of the neighbour of track ``slots[t]``, made from ``own``, for every ``t``.

    Parameters
    ----------
    slots : (m,) int64
        Each observation's track: its row of ``win``, ``count`` and ``est`` (``count`` 0: no track yet).
    z, vel : (m, 2) float64
        The observed positions, and the neighbours' observed velocities over the last interval.
    own : (2,) float64
        Where the observing robot is.
    within : (m,) float64
        The distance for ``within_std`` (NaN: not asked).
    dt, walk : float
        The time between observations, and the random walk's variance per step.
    noise, sigma : float
        The noise model (``sigma`` if nonzero, else ``noise l^2``).
    radius : float
        The reaction radius: a track starts within it and is lost when its estimate leaves it.
    iterations : int
        The re-weighting passes.
    win : (cap, W, 6) float64
        Each track's window, oldest first: the observation, the observer's position, the known displacement into
        it (its velocity times ``dt``); updated.
    count : (cap,) int64
        Each track's observations in the window; set to 0 for a track lost without a new one.
    est : (cap, 5) float64
        Each track's estimate ``(px, py, P)`` and latest observed velocity ``(vx, vy)``; updated.
    out : (m, 4) float64
        The estimates ``(px, py, P, within_std)`` (NaN where there is none, or ``within`` is NaN).
    out_n : (m,) int64
        The observations each estimate fuses (0: none, the neighbour beyond the radius and no track kept).
    """
    cap_w = win.shape[1]
    dx, dy = np.empty(cap_w), np.empty(cap_w)  # the displacement from the first observation to each
    gx, gy = np.empty(cap_w), np.empty(cap_w)  # the estimate of each past position
    g, keep = np.empty(cap_w), np.empty(cap_w)
    ox, oy = own[0], own[1]
    for t in range(slots.shape[0]):
        s = slots[t]
        zx, zy = z[t, 0], z[t, 1]
        wt = within[t]
        n = count[s]
        alive = False
        if n > 0:  # an existing track: the window takes the observation (the oldest leaves a full one)
            if n == cap_w:
                for k in range(cap_w - 1):
                    for c in range(6):
                        win[s, k, c] = win[s, k + 1, c]
            else:
                n += 1
            w = win[s, n - 1]
            w[0], w[1], w[2], w[3], w[4], w[5] = zx, zy, ox, oy, vel[t, 0] * dt, vel[t, 1] * dt
            count[s] = n
            cx, cy = 0.0, 0.0
            for k in range(n):  # the cumulative sum of the steps less the first (the plain form's order)
                cx += win[s, k, 4]
                cy += win[s, k, 5]
                dx[k], dy[k] = cx - win[s, 0, 4], cy - win[s, 0, 5]
            bx, by = est[s, 0] - dx[n - 2], est[s, 1] - dy[n - 2]
            for k in range(n):  # the previous estimate (at the one before last), moved along the track
                gx[k], gy[k] = bx + dx[k], by + dy[k]
            px = py = P = 0.0
            for _ in range(iterations):
                g[0] = 1.0  # the scalar recursion of the gains; the estimate is linear in the observations
                ex, ey = gx[0] - win[s, 0, 2], gy[0] - win[s, 0, 3]
                P = _var2(ex * ex + ey * ey, noise, sigma)
                for k in range(1, n):
                    P += walk
                    ex, ey = gx[k] - win[s, k, 2], gy[k] - win[s, k, 3]
                    gk = P / (P + _var2(ex * ex + ey * ey, noise, sigma))
                    g[k] = gk
                    P *= 1.0 - gk
                acc = 1.0
                keep[n - 1] = 1.0
                for k in range(n - 1, 0, -1):  # prod_{m > k} (1 - g_m)
                    acc *= 1.0 - g[k]
                    keep[k - 1] = acc
                px = py = 0.0
                for k in range(n):  # every observation carried to the last one's time
                    wk = g[k] * keep[k]
                    px += wk * (win[s, k, 0] + (dx[n - 1] - dx[k]))
                    py += wk * (win[s, k, 1] + (dy[n - 1] - dy[k]))
                for k in range(n):
                    gx[k], gy[k] = px - (dx[n - 1] - dx[k]), py - (dy[n - 1] - dy[k])
            if not math.hypot(px - ox, py - oy) > radius:  # kept
                alive = True
                est[s, 0], est[s, 1], est[s, 2], est[s, 3], est[s, 4] = px, py, P, vel[t, 0], vel[t, 1]
                out[t, 0], out[t, 1], out[t, 2], out[t, 3] = px, py, P, np.nan
                out_n[t] = n
                if wt == wt:  # the error's std should the neighbour be within ``wt`` now
                    total, before, acc = 0.0, 0.0, 0.0
                    for k in range(n):
                        wk = g[k] * keep[k]
                        mx = (ox - win[s, k, 2]) - (dx[n - 1] - dx[k])  # the pair's known relative displacement
                        my = (oy - win[s, k, 3]) - (dy[n - 1] - dy[k])
                        far = wt + math.sqrt(mx * mx + my * my)  # the farthest it was then
                        total += wk * wk * _var2(far * far, noise, sigma)
                        if k < n - 1:
                            acc += wk
                            before += acc * acc
                    out[t, 3] = math.sqrt(total + walk * before)
        if not alive:  # no track, or it was lost: the observation starts one within the radius
            d_obs = math.hypot(zx - ox, zy - oy)
            if d_obs > radius:
                count[s] = 0
                out_n[t] = 0
                out[t, 0] = out[t, 1] = out[t, 2] = out[t, 3] = np.nan
            else:
                w = win[s, 0]
                w[0], w[1], w[2], w[3], w[4], w[5] = zx, zy, ox, oy, 0.0, 0.0
                count[s] = 1
                P = _var2(d_obs * d_obs, noise, sigma)
                est[s, 0], est[s, 1], est[s, 2], est[s, 3], est[s, 4] = zx, zy, P, vel[t, 0], vel[t, 1]
                out[t, 0], out[t, 1], out[t, 2] = zx, zy, P
                out[t, 3] = math.sqrt(_var2(wt * wt, noise, sigma)) if wt == wt else np.nan
                out_n[t] = 1
