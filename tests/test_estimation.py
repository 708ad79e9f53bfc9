"""Perception (cca_opt.fleet.estimation): the Kalman tracker on synthetic tracks, the risk bound, closed loop."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cca_opt import ProblemError
from cca_opt.fleet.estimation import Tracker, check_tracker_options, quantile, risk_extra, safety_extra
from cca_opt.sim import simulate
from cca_opt.sim.simulate_fleet import simulate_fleet

DT = 0.5


def _track(rng, steps, sigma=0.0, noise=0.0, velocity_known=True, q=0.0, start=(6.0, 0.0), options=None):
    """A neighbour moving with a new random velocity at every step, observed from the origin.

    Returns the tracker's estimates, the raw observations and the truth at every step.
    """
    tr = Tracker("kalman", dt=DT, noise=noise, sigma=sigma, options=options or {"process_noise": q})
    p, v = np.array(start, float), np.array([-0.3, 0.1])
    est, raw, true = [], [], []
    for k in range(steps):
        if k:
            if velocity_known:
                v = rng.uniform(-0.4, 0.4, 2)
                p = p + v * DT
            else:  # white acceleration of density q, sampled exactly
                cov = q * np.array([[DT**3 / 3, DT**2 / 2], [DT**2 / 2, DT]])
                w = np.linalg.cholesky(cov) @ rng.standard_normal((2, 2))
                p, v = p + v * DT + w[0], v + w[1]
        s = sigma if sigma else noise * float(np.hypot(*p)) ** 2
        z = p + s * rng.standard_normal(2)
        est.append(tr.observe("b", np.zeros(2), z, v if velocity_known else None))
        raw.append(z)
        true.append(p.copy())
    return est, np.array(raw), np.array(true)


def _nees(e, truth):
    err = e.position - truth
    return float(err @ np.linalg.solve(e.cov, err))


@pytest.mark.parametrize("velocity_known", [True, False])
def test_the_filtered_error_is_below_the_raw_error_and_the_covariance_is_consistent(velocity_known):
    """Over independent tracks, the last step's normalised error is chi-square with 2 degrees of freedom."""
    rng = np.random.default_rng(11)
    q = 0.0 if velocity_known else 0.05
    nees, raw_sq, est_sq = [], [], []
    for _ in range(400):
        est, raw, true = _track(rng, 25, sigma=0.3, velocity_known=velocity_known, q=q)
        nees.append(_nees(est[-1], true[-1]))
        raw_sq.append(np.sum((raw[-1] - true[-1]) ** 2))
        est_sq.append(np.sum((est[-1].position - true[-1]) ** 2))
    # the mean of 400 chi-square(2) draws: 2 with a standard error of 0.1
    assert abs(np.mean(nees) - 2.0) < 0.4, np.mean(nees)
    assert np.mean(np.array(nees) > 5.991) < 0.05 + 0.035  # the 95 % quantile of chi-square(2)
    # known velocities: the track's samples average; unknown ones: the process noise limits the gain
    assert math.sqrt(np.mean(est_sq)) < (0.6 if velocity_known else 0.85) * math.sqrt(np.mean(raw_sq))


def test_the_papers_distance_dependent_noise_is_tracked_consistently():
    """sigma = 0.05 l^2 approaching from 6 m: re-weighting the track keeps the covariance honest near."""
    rng = np.random.default_rng(3)
    nees, raw_sq, est_sq = [], [], []
    for _ in range(300):
        est, raw, true = _track(rng, 14, noise=0.05, start=(6.0, 0.5), options={"process_noise": 0.0})
        nees.append(_nees(est[-1], true[-1]))
        raw_sq.append(np.sum((raw[-1] - true[-1]) ** 2))
        est_sq.append(np.sum((est[-1].position - true[-1]) ** 2))
    # a consistent 2-D estimate has NEES ~ chi^2(2), mean 2: within three standard errors of the sample's mean
    se = np.std(nees) / math.sqrt(len(nees))
    assert abs(np.mean(nees) - 2.0) < 3 * se, (np.mean(nees), se)
    assert math.sqrt(np.mean(est_sq)) < 0.85 * math.sqrt(np.mean(raw_sq))


def test_none_passes_the_observation_through_with_its_noise():
    tr = Tracker("none", noise=0.05, reaction_radius=7.0)
    e = tr.observe(1, [0.0, 0.0], [3.0, 4.0], [1.0, 0.0])
    assert np.array_equal(e.position, [3.0, 4.0]) and e.std == pytest.approx(0.05 * 25)
    assert np.allclose(e.cov, (0.05 * 25) ** 2 * np.eye(2)) and e.measurements == 1
    assert tr.observe(1, [0.0, 0.0], [8.0, 0.0]) is None and not tr.tracks


def test_a_track_starts_within_the_reaction_radius_and_is_lost_outside_it():
    tr = Tracker("kalman", sigma=0.01, reaction_radius=5.0)
    assert tr.observe("b", [0, 0], [6.0, 0.0], [0.0, 0.0]) is None and not tr.tracks
    e = tr.observe("b", [0, 0], [4.0, 0.0], [-1.0, 0.0])
    assert e.measurements == 1 and "b" in tr.tracks
    e = tr.observe("b", [0, 0], [3.5, 0.0], [-1.0, 0.0])
    assert e.measurements == 2 and e.std < 0.01
    assert tr.observe("b", [0, 0], [9.0, 0.0], [11.0, 0.0]) is None and "b" not in tr.tracks
    tr.observe("c", [0, 0], [1.0, 0.0], [0.0, 0.0])
    tr.forget(keep=[])
    assert not tr.tracks


def _reference(track, own, z, v, within, var, walk, dt, radius, window=30, passes=3):
    """The known-velocity filter restated in plain NumPy (``formulations/perception.md`` §2): one observation.

    ``track``: ``{"obs": [(z, own, step), ...], "p": estimate}`` or None. Returns the track (None: none kept) and
    the estimate ``(position, P, measurements, within_std)`` (None: beyond the radius).
    """
    if track is not None:
        obs = (track["obs"] + [(z, own, v * dt)])[-window:]
        zs, os_, st = (np.array(a) for a in zip(*obs))
        d = np.cumsum(st, axis=0) - st[0]  # the known displacement from the first observation
        after = d[-1] - d
        guess = track["p"] - d[-2] + d  # the previous estimate carried back along the track
        for _ in range(passes):  # each observation's variance at the estimate of where it was made
            r = var(np.hypot(*(guess - os_).T))
            g, P = [1.0], r[0]
            for rk in r[1:]:
                P += walk
                g.append(P / (P + rk))
                P *= 1.0 - g[-1]
            g = np.array(g)
            w = g * np.append(np.cumprod((1.0 - g[1:])[::-1])[::-1], 1.0)  # each observation's weight
            p = w @ (zs + after)
            guess = p - after
        if np.hypot(*(p - own)) <= radius:
            moved = np.hypot(*((own - os_) - after).T)
            before = np.cumsum(w)[:-1]
            std = math.sqrt(np.sum(w * w * var(within + moved)) + walk * np.sum(before**2))
            return {"obs": obs, "p": p}, (p, P, len(obs), std)
    l_obs = float(np.hypot(*(z - own)))
    if l_obs > radius:
        return None, None
    return {"obs": [(z, own, np.zeros(2))], "p": z}, (z, float(var(l_obs)), 1, math.sqrt(var(within)))


@pytest.mark.parametrize("noise,sigma,q", [(0.05, 0.0, 0.01), (0.05, 0.0, 0.0), (0.0, 0.2, 0.1)])
def test_the_compiled_known_velocity_filter_equals_its_plain_statement(noise, sigma, q):
    """Many neighbours at once, coming, going and staying past a full window: the compiled tracker
    (``observe_many``, and ``observe`` one at a time) gives the plain recursion's estimates, to rounding."""
    rng = np.random.default_rng(17)
    radius, m = 8.0, 12
    opts = {"process_noise": q, "velocity_noise": 2e-3}
    many, one = (Tracker("kalman", dt=DT, noise=noise, sigma=sigma, reaction_radius=radius, options=opts)
                 for _ in range(2))  # fmt: skip
    walk = many.walk
    assert walk == pytest.approx((2e-3 * DT) ** 2 + q * DT**3 / 3)

    def var(distance):
        d = np.asarray(distance, float)
        return np.maximum((np.full_like(d, sigma) if sigma else noise * d**2) ** 2, 1e-24)

    tracks = [None] * m
    p = rng.uniform(-radius - 2, radius + 2, (m, 2))
    own = np.zeros(2)
    compared, longest = 0, 0
    for k in range(70):
        v = rng.uniform(-0.6, 0.6, (m, 2)) - 0.1 * (p - own)  # wandering round the robot, in and out of range
        p, own = p + v * DT, own + rng.uniform(-0.2, 0.2, 2)
        l_true = np.hypot(*(p - own).T)
        z = p + (sigma if sigma else noise * l_true[:, None] ** 2) * rng.standard_normal((m, 2))
        within = rng.uniform(0.5, 3.0, m)
        keys = [j for j in rng.permutation(m).tolist() if j < 3 or rng.random() < 0.9]  # some unobserved: lost
        got = many.observe_many(keys, own, z[keys], v[keys], within[keys])
        for t, j in enumerate(keys):
            e1 = one.observe(j, own, z[j], v[j], float(within[j]))
            tracks[j], want = _reference(tracks[j], own, z[j], v[j], within[j], var, walk, DT, radius)
            e = got[t]
            assert (e is None) == (want is None) == (e1 is None) == (not got.seen[t]), (k, j)
            if want is None:
                continue
            assert np.array_equal(e.position, e1.position) and e.within_std == e1.within_std  # one, or many at once
            assert e.measurements == want[2] == got.measurements[t] and np.array_equal(e.velocity, v[j])
            assert np.allclose(e.position, want[0], rtol=1e-12, atol=1e-12 * radius), (k, j)
            assert np.allclose(e.cov, want[1] * np.eye(2), rtol=1e-12, atol=0), (k, j)
            assert e.within_std == pytest.approx(want[3], rel=1e-12) and got.within_std[t] == e.within_std
            assert got.std[t] == pytest.approx(e.std, rel=1e-15)
            compared, longest = compared + (want[2] > 1), max(longest, want[2])
        for j in set(range(m)) - set(keys):  # not observed this step: lost
            tracks[j] = None
        many.forget(keys)
        one.forget(keys)
        assert set(many.tracks) == set(one.tracks) == {j for j in range(m) if tracks[j] is not None}
    assert compared > 200 and longest == 30  # the window filled, and moved on


def test_observe_many_without_velocities_or_kalman_is_observe_one_by_one():
    """The four-state filter and the estimator ``none`` take each key in turn; ``within_std`` only where asked."""
    for est, vs in (("kalman", None), ("none", [[0.1, 0.0], [0.0, 0.2]])):
        a, b = Tracker(est, sigma=0.1, reaction_radius=5.0), Tracker(est, sigma=0.1, reaction_radius=5.0)
        for z in ([[1.0, 2.0], [6.0, 0.0]], [[1.1, 2.0], [4.0, 0.0]]):
            got = a.observe_many(["x", "y"], [0.0, 0.0], z, vs, [1.0, 1.0])
            want = [b.observe(k, [0.0, 0.0], z[t], None if vs is None else vs[t], 1.0) for t, k in enumerate("xy")]
            assert got.seen.tolist() == [w is not None for w in want]
            for t, w in enumerate(want):
                if w is not None:
                    assert np.array_equal(got[t].position, w.position) and got[t].std == w.std
                    assert got.within_std[t] == w.within_std == got[t].within_std
    assert Tracker("kalman").observe_many(["x"], [0, 0], [[1.0, 0.0]], [[0.0, 0.0]]).within_std is None


def test_the_fleet_perception_fuses_each_neighbour_as_the_tracker_does():
    """``Perception`` (and the Controller: both through ``Tracker.estimate``) batches each robot's neighbours into one
    call: the same estimates and margins as
    ``Tracker.observe`` and ``error_bound`` one neighbour at a time."""
    from cca_opt.fleet.estimation import check_tracker_options, error_bound
    from cca_opt.sim.fleet_scenarios import get_fleet_scenario
    from cca_opt.sim.simulate_fleet import Perception

    sc = get_fleet_scenario("circle", n=6, seed=0)
    opts = check_tracker_options(None)
    per = Perception(sc, "kalman", 0.05, 0.0, 0.5, 0.01, opts, bound="disc")
    ref = [Tracker("kalman", dt=sc.dt, noise=0.05, reaction_radius=sc.neighbour_dist,
                   v_scale=float(np.max(sc.fleet.v_max)), options=opts) for _ in range(6)]  # fmt: skip
    rng = np.random.default_rng(2)
    pos, vel = sc.fleet.positions.copy(), sc.fleet.velocities.copy()
    for _ in range(12):
        vel = rng.uniform(-0.5, 0.5, vel.shape)
        pos = pos + 0.5 * (vel - 0.2 * pos) * sc.dt
        d = np.hypot(*(pos[None] - pos[:, None]).transpose(2, 0, 1))
        views = pos[None] + 0.05 * d[..., None] ** 2 * rng.standard_normal((6, 6, 2))
        views[np.arange(6), np.arange(6)] = pos
        out, extra = per(views, pos, vel)
        for i in range(6):
            seen = []
            for j in range(6):
                e = None if j == i else ref[i].observe(j, pos[i], views[i, j], vel[j], per.within[i, j])
                assert (e is None) == (extra[i, j] == 0 and np.array_equal(out[i, j], views[i, j]) and j not in
                                       per.trackers[i].tracks)  # fmt: skip
                if e is not None:
                    seen.append(j)
                    assert np.array_equal(out[i, j], e.position) and extra[i, j] == error_bound(e, 0.5, 0.01)
            ref[i].forget(seen)


@pytest.mark.parametrize(
    "p_hat,cov,radius,eps",
    [((3.0, 0.0), 0.05**2 * np.eye(2), 1.0, 0.01),
     ((2.0, 0.0), 0.1**2 * np.eye(2), 1.2, 0.1),
     ((5.0, 1.0), 0.3**2 * np.eye(2), 1.0, 0.01),
     ((3.0, 1.0), np.array([[0.02, 0.01], [0.01, 0.05]]), 1.0, 0.05),
     ((4.0, -2.0), np.array([[0.09, -0.02], [-0.02, 0.01]]), 0.8, 0.02)],
)  # fmt: skip
@pytest.mark.parametrize("horizon", [math.inf, 2.0])
def test_the_risk_bound_against_monte_carlo(p_hat, cov, radius, eps, horizon):
    """A relative velocity on either leg of the widened cone lies in the true (truncated) CVO w.p. <= eps.

    With isotropic noise the bound is tight on the legs of the infinite cone.
    """
    rng = np.random.default_rng(7)
    p_hat = np.asarray(p_hat)
    grown = radius + risk_extra(cov, eps)
    d = float(np.hypot(*p_hat))
    half = math.asin(grown / d)
    theta = math.atan2(p_hat[1], p_hat[0])
    n = 200_000
    se = math.sqrt(eps * (1 - eps) / n)
    p = rng.multivariate_normal(p_hat, cov, n)
    for sign in (1, -1):
        speed = 1.0 if math.isinf(horizon) else (d * math.cos(half)) / horizon  # reaching the tangent at the horizon
        w = speed * np.array([math.cos(theta + sign * half), math.sin(theta + sign * half)])
        t = np.clip(p @ w / (w @ w), 0.0, horizon)
        inside = np.hypot(*(p - t[:, None] * w).T) < radius
        rate = inside.mean()
        assert rate <= eps + 4 * se, (sign, rate)
        if math.isinf(horizon) and np.allclose(cov, cov[0, 0] * np.eye(2)):
            assert rate >= eps - 4 * se - 0.02 * eps, (sign, rate)


@settings(max_examples=50, deadline=None)
@given(st.floats(1e-4, 1.0), st.floats(1e-4, 0.5), st.floats(0.0, 3.0))
def test_the_inflation_is_the_quantile_times_the_worst_standard_deviation(std, eps, kappa):
    from cca_opt.fleet.estimation import Estimate

    cov = np.diag([std**2, (0.5 * std) ** 2])
    assert risk_extra(cov, eps) == pytest.approx(quantile(eps) * std)
    assert risk_extra(cov, 0.0) == 0.0
    e = Estimate(np.zeros(2), None, cov, 3)
    assert safety_extra(e, kappa, eps) == pytest.approx((kappa + quantile(eps)) * std)


@pytest.mark.parametrize("risk", [0.5, 0.6, 0.7, 0.999])
def test_a_risk_of_a_half_or_more_is_refused_its_margin_would_not_grow(risk):
    """``z_(1-eps)`` is 0 at eps = 1/2 and negative above: the inflation would shrink the radius."""
    from cca_opt.fleet.estimation import check_risk

    assert quantile(risk) <= 0.0
    with pytest.raises(ProblemError, match=r"risk must be a probability in \[0, 0.5\)"):
        check_risk(risk)
    assert check_risk(0.49) == 0.49 and quantile(0.49) > 0 and check_risk(0) == 0.0


def test_closed_loop_runs_with_the_estimator_reproduce_by_seed():
    kw = {"estimator": "kalman", "risk": 0.01}
    a = simulate("aslant", "fcca", "dual", seed=2, **kw)
    b = simulate("aslant", "fcca", "dual", seed=2, **kw)
    c = simulate("aslant", "fcca", "dual", seed=3, **kw)
    assert np.array_equal(a.trajectory.positions, b.trajectory.positions)
    assert not np.array_equal(a.trajectory.positions, c.trajectory.positions)
    tr = a.trajectory
    near = np.isfinite(tr.estimate_std)
    assert near.any() and np.all(tr.extra[near] == pytest.approx(quantile(0.01) * tr.estimate_std[near]))
    assert a.config["estimator"] == "kalman" and a.config["risk"] == 0.01
    f1 = simulate_fleet("circle_jittered", "fcca", n=5, seed=1, noise=0.01, **kw)
    f2 = simulate_fleet("circle_jittered", "fcca", n=5, seed=1, noise=0.01, **kw)
    assert np.array_equal(f1.trajectory.positions, f2.trajectory.positions)


@pytest.mark.parametrize("name", ["orthogonal", "face_to_face"])
def test_a_fleet_of_two_under_the_papers_noise_never_touches_and_tracks_its_neighbour_throughout(name):
    """With the fleet's default risk bound (the chance constraint), no contact in the paper's noise; and each robot of
    the fleet tracks the other from the first step (a fleet knows its members: no track starts again from one wild
    observation), where the pair simulator starts its track within the reaction radius."""
    from cca_opt.sim.fleet_scenarios import get_fleet_scenario
    from cca_opt.sim.simulate_fleet import Perception

    for seed in range(4):
        assert not simulate_fleet(name, "fcca", estimator="kalman", seed=seed).paper_metrics["collided"]
    sc = get_fleet_scenario(name)
    fleet_view = Perception(sc, "kalman", 0.05, 0.0, 0.0, 0.01, check_tracker_options(None), bound="disc",
                            track_all=True)  # fmt: skip
    pair_view = Perception(sc, "kalman", 0.05, 0.0, 0.0, 0.01, check_tracker_options(None))
    pos, vel = sc.fleet.positions, sc.fleet.velocities
    views = np.broadcast_to(pos, (2, 2, 2)).copy()
    fleet_view(views, pos, vel)
    pair_view(views, pos, vel)
    assert len(fleet_view.trackers[0].tracks) == 1 and len(pair_view.trackers[0].tracks) == 0  # 20 m apart


def test_orca_in_both_simulators_sees_the_same_estimates():
    """ORCA through the fleet simulator with the estimator and the risk bound runs as in the pair simulator: the
    same robots' paths while they are far apart (beyond ORCA's horizon of influence), and no contact in either."""
    kw = {"estimator": "kalman", "risk": 0.01, "seed": 4}
    pair = simulate("face_to_face", "orca", "pyrvo", **kw)
    fleet = simulate_fleet("face_to_face", "orca", **kw)
    assert not pair.metrics["collided"] and not fleet.paper_metrics["collided"]
    assert np.allclose(pair.trajectory.positions[:6], fleet.trajectory.positions[:6], atol=1e-6)


def test_the_estimate_beats_the_latest_sample_in_closed_loop():
    """In the paper's runs, the estimate is nearer the truth than the sample it is made from, near the other robot."""
    raw, est = [], []
    for seed in range(6):
        tr = simulate("face_to_face", "fcca", "dual", seed=seed, estimator="kalman", kappa=1.0).trajectory
        true = tr.positions[:-1, ::-1]
        near = np.isfinite(tr.estimate_std) & (tr.distance[:, None] < 4.0)
        raw.append(np.sum((tr.perceived - true) ** 2, axis=-1)[near])
        est.append(np.sum((tr.estimated - true) ** 2, axis=-1)[near])
    assert np.mean(np.concatenate(est)) < 0.7 * np.mean(np.concatenate(raw))


@pytest.mark.parametrize(
    "call,match",
    [(lambda: simulate("aslant", risk=-0.1), "risk"),
     (lambda: simulate("aslant", risk=1.0), "risk must be a probability"),
     (lambda: simulate("aslant", estimator="ekf"), "unknown estimator 'ekf'; estimators: none, kalman"),
     (lambda: simulate("aslant", estimator_options={"q": 1}), "unknown option.*for the estimator"),
     (lambda: simulate("aslant", estimator_options={"velocity_noise": 0}), "velocity_noise"),
     (lambda: simulate_fleet("circle", risk=2), "risk must be a probability"),
     (lambda: simulate("aslant", risk=0.7), r"risk must be a probability in \[0, 0.5\)"),
     (lambda: simulate_fleet("circle", "orca", n=4, risk=0.6), r"risk must be a probability in \[0, 0.5\)"),
     (lambda: simulate_fleet("circle", n=4, risk=0.5), r"risk must be a probability in \[0, 0.5\)"),
     (lambda: simulate_fleet("circle", estimator=None), "unknown estimator"),
     (lambda: Tracker("kalman", dt=0), "dt")],
)  # fmt: skip
def test_bad_perception_options(call, match):
    with pytest.raises(ProblemError, match=match):
        call()


def test_the_controller_tracks_its_neighbours_by_id():
    from cca_opt import Controller

    rng = np.random.default_rng(5)
    ctrl = Controller(radius=0.5, estimator="kalman", risk=0.01, sigma=0.3, dt=DT, reaction_radius=20.0)
    plain = Controller(radius=0.5)
    pb, vb = np.array([6.0, 0.3]), np.array([-0.5, 0.0])
    stds = []
    for _ in range(8):
        z = pb + 0.3 * rng.standard_normal(2)
        own = {"position": [0.0, 0.0], "velocity": [0.0, 0.0], "direction": 0.0}
        nb = {"position": z, "velocity": vb, "direction": math.pi, "id": "b"}
        cmd = ctrl.step(own, [nb])
        stds.append(cmd.info["estimates"]["b"]["std"])
        assert np.all(np.isfinite(cmd.velocity)) and "estimates" not in plain.step(own, [nb]).info
        pb = pb + vb * DT
    assert stds[0] == pytest.approx(0.3) and stds[-1] < 0.15 and np.all(np.diff(stds) < 0)
    assert np.hypot(*(np.array(cmd.info["estimates"]["b"]["position"]) - (pb - vb * DT))) < 0.3
    ctrl.reset()
    assert not ctrl.tracker.tracks
    with pytest.raises(ProblemError, match="risk"):
        Controller(risk=1.5)
    with pytest.raises(ProblemError, match=r"risk must be a probability in \[0, 0.5\)"):  # at construction
        Controller(risk=0.6, estimator="kalman", sigma=0.3)
    with pytest.raises(ProblemError, match="estimator"):
        Controller(estimator="particle")
