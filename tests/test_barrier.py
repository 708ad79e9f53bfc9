"""The barrier certificates, centralised and decentralised (cca_opt.baselines.barrier; formulations/barrier.md)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from cca_opt.baselines.barrier import BarrierCertificates, DecentralisedBarrier
from cca_opt.pair.geometry import min_distance


def _crowd(seed, n, r):
    """n robots of radius r, packed 0-2r apart, each preferring full speed toward the middle."""
    rng = np.random.default_rng(seed)
    pos = [np.zeros(2)]
    while len(pos) < n:
        th = rng.uniform(0, 2 * np.pi)
        p = pos[int(rng.integers(len(pos)))] + 2 * r * rng.uniform(1.0, 2.0) * np.array([np.cos(th), np.sin(th)])
        if all(np.hypot(*(p - q)) > 2 * r for q in pos):
            pos.append(p)
    pos = np.array(pos)
    pref = -(pos - pos.mean(axis=0))
    pref = pref / np.maximum(np.hypot(*pref.T), 1e-9)[:, None]
    return pos, pref, np.full(n, r), np.full(n, 1.0)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(2, 8), st.sampled_from([0.1, 0.25, 0.5]), st.sampled_from([0.17, 1.5]))
def test_the_discrete_barrier_keeps_every_pair_apart_over_the_step(seed, n, dt, r):
    """The exact discrete-time form (linear h = |dx|^2 - d_s^2, gamma = 1/dt): every pair at least d_s apart over the
    whole step, in continuous time; centralised, and decentralised with each robot its share from the same view."""
    pos, pref, radius, v_max = _crowd(seed, n, r)
    views = np.broadcast_to(pos, (n, n, 2))
    for u in (BarrierCertificates(radius, v_max, dt=dt).step(pos, pref),
              DecentralisedBarrier(radius, v_max, dt=dt).step(views, pref)):
        assert np.all(np.hypot(*u.T) <= v_max * (1 + 1e-9))
        for i in range(n):
            for j in range(i + 1, n):
                assert min_distance(pos[i], pos[j], u[i], u[j], dt) >= (radius[i] + radius[j]) * (1 - 1e-6)


def test_the_barrier_moves_the_robots_when_nothing_binds():
    pos = np.array([[0.0, 0.0], [10.0, 0.0]])
    pref = np.array([[0.5, 0.0], [0.0, 1.0]])
    assert np.allclose(BarrierCertificates([0.5, 0.5], [1.0, 1.0], dt=0.5).step(pos, pref), pref, atol=1e-6)
    assert np.allclose(DecentralisedBarrier([0.5, 0.5], [1.0, 1.0], dt=0.5).step(np.broadcast_to(pos, (2, 2, 2)), pref),
                       pref, atol=1e-9)  # fmt: skip
