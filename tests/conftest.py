"""Shared fixtures and hypothesis strategies."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

import cca_opt
from cca_opt.pair.sampling import random_encounter

# Derandomised by default, so that every run of the suite (CI included) checks the same
# examples; `pytest --hypothesis-profile=explore` searches new ones.
settings.register_profile(
    "default", deadline=None, max_examples=60, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile(
    "explore",
    deadline=None,
    max_examples=500,
    derandomize=False,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("default")

#: Every (method, backend) pair that solve() runs, with options for the grids kept small.
RUNS = [
    ("fcca", "grid", {"resolution": 8}),
    ("fcca", "clarabel", {}),
    ("fcca", "cvxpy", {}),
    ("fcca", "ipopt", {}),
    ("dcca", "grid", {"resolution": 8}),
    ("dcca", "grid", {"resolution": 8, "relative": "nearest"}),
    ("dcca", "clarabel", {}),
    ("dcca", "clarabel", {"relative": "nearest"}),
    ("dcca", "cvxpy", {}),
    ("dcca", "cvxpy", {"relative": "nearest"}),
    ("scca", "analytic", {}),
]


def run_id(run):
    method, backend, opts = run
    return "-".join([method, backend, *(f"{k}={v}" for k, v in opts.items())])


finite = st.floats(allow_nan=False, allow_infinity=False)
coord = st.floats(-20.0, 20.0, allow_nan=False)
angle = st.floats(-np.pi, np.pi, allow_nan=False)


def previous_velocity(v_max):
    """A previous velocity in the speed disk: at rest, at full speed or inside."""
    fraction = st.one_of(st.just(0.0), st.just(1.0), st.floats(0.0, 1.0))
    return st.tuples(fraction, angle).map(lambda fa: v_max * fa[0] * np.array([np.cos(fa[1]), np.sin(fa[1])]))


@st.composite
def extreme_encounters(draw):
    """Valid encounters at the edges of scale: speed ratios 1e-6..1e6, radii 1e-3..1e3,
    weights 1e-3..1e3, distances just outside contact or far."""
    log = lambda lo, hi: st.floats(lo, hi).map(lambda x: 10.0**x)  # noqa: E731
    radius_a, radius_b = draw(log(-3, 3)), draw(log(-3, 3))
    v_max_a = draw(log(-3, 3))
    v_max_b = v_max_a * draw(log(-6, 6))
    rr = radius_a + radius_b
    gap = draw(st.one_of(log(-6, -2), log(-2, 1)))
    direction = draw(angle)
    p_a = np.array([draw(coord), draw(coord)])
    p_b = p_a + rr * (1 + gap) * np.array([np.cos(direction), np.sin(direction)])
    r_a = draw(angle)
    r_b = draw(st.one_of(st.just(r_a + np.pi), angle))
    return cca_opt.Encounter(
        p_a, p_b, draw(previous_velocity(v_max_a)), draw(previous_velocity(v_max_b)), r_a, r_b,
        radius_a=radius_a, radius_b=radius_b, v_max_a=v_max_a, v_max_b=v_max_b,
        w_v=draw(log(-3, 3)), w_e=draw(log(-3, 3)),
    )  # fmt: skip


@st.composite
def encounters(draw, overlap: bool = True):
    """Random encounters, degenerate ones included (zero velocities, equal directions)."""
    radius_a = draw(st.floats(0.1, 2.0))
    radius_b = draw(st.floats(0.1, 2.0))
    p_a = np.array([draw(coord), draw(coord)])
    dist = draw(st.floats(0.05 if overlap else (radius_a + radius_b) * 1.05, 15.0))
    direction = draw(angle)
    p_b = p_a + dist * np.array([np.cos(direction), np.sin(direction)])
    v_max_a = draw(st.floats(0.1, 3.0))
    v_max_b = draw(st.floats(0.1, 3.0))
    r_a = draw(angle)
    r_b = draw(st.one_of(st.just(r_a), angle))
    v_a = draw(previous_velocity(v_max_a))
    v_b = draw(previous_velocity(v_max_b))
    return cca_opt.Encounter(
        p_a,
        p_b,
        v_a,
        v_b,
        r_a,
        r_b,
        radius_a=radius_a,
        radius_b=radius_b,
        v_max_a=v_max_a,
        v_max_b=v_max_b,
        w_v=draw(st.floats(0.0, 5.0)),
        w_e=draw(st.floats(0.05, 5.0)),
    )


@st.composite
def colliding_encounters(draw):
    """Encounters whose own optima predict a collision."""
    seed = draw(st.integers(0, 2**32 - 1))
    return random_encounter(np.random.default_rng(seed), collision=True)


def seeded_encounters(count: int, seed: int = 2004, collision=True):
    rng = np.random.default_rng(seed)
    return [random_encounter(rng, collision=collision) for _ in range(count)]


@pytest.fixture(scope="session")
def face_to_face():
    """Symmetric face-to-face encounter at distance 10 (hand-derived answers in the tests)."""
    return cca_opt.paper_encounter(np.pi, distance=5.0)
