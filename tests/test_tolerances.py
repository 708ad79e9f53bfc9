"""The package's tolerances (cca_opt/tolerances.py) and the one judge of "do the own optima collide?"."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import cca_opt
from cca_opt import Encounter
from cca_opt.pair.core import fcca_pieces, own_optima_safe, stacked
from cca_opt.pair.evaluation import own_optima
from cca_opt.pair.geometry import pair_geometry
from cca_opt.tolerances import SAFE_TOL, TIE_TOL, relative_scale


def test_relative_scale_is_one_near_zero_and_the_largest_magnitude_above():
    assert relative_scale() == 1.0 and relative_scale(0.5, -0.2) == 1.0
    assert relative_scale(3.0, -7.5, 2.0) == 7.5 and relative_scale(np.float64(-2.0)) == 2.0


def test_the_options_defaults_are_the_tolerances():
    from cca_opt.pair.registry import COMMON_OPTIONS

    assert COMMON_OPTIONS["tie_tol"].default == TIE_TOL


@settings(max_examples=60, deadline=None)
@given(off=st.sampled_from([-4.0, -0.5, 0.0, 0.5, 4.0]), along=st.floats(0.3, 0.95), d=st.floats(2.0, 6.0),
       side=st.sampled_from(["left", "right"]), v_max=st.floats(0.5, 2.0))  # fmt: skip
def test_the_pair_and_the_crowd_judge_the_own_optima_alike(off, along, d, side, v_max):
    """Own optima a few SAFE_TOL of the speed scale inside or outside a leg of the cone: the pair's solve,
    the crowd's compiled pair programs and the Python judge say the same (the right of way calls the latter)."""
    p, rr = np.array([d, 0.0]), 1.5
    geo = pair_geometry(p, rr)
    n, b = geo.normal(side), float(geo.offset(side))
    scale = 2 * v_max
    # a relative velocity along the leg, ``off`` SAFE_TOL scale off it (positive: into the cone)
    leg = geo.edge(side)
    rel = along * v_max * leg + (b + off * SAFE_TOL * scale) * n
    e = Encounter(p_a=[0, 0], p_b=p, v_a=rel, v_b=[0, 0], r_a=0.0, r_b=0.0, radius_a=1.0, radius_b=0.5,
                  v_max_a=v_max, v_max_b=v_max, w_v=0.0, w_e=1.0)  # fmt: skip
    a, o = own_optima(e)
    assert np.allclose(a - o, rel, rtol=0, atol=1e-15)
    safe = bool(own_optima_safe(geo, a - o, scale))
    assert safe == (off < 1)  # within the tolerance: safe
    if abs(off) > 1:  # clear of the boundary, the geometry says the same
        assert bool(geo.contains(a - o)) == (off > 0)
    assert (cca_opt.solve(e, "fcca", "dual").side is None) == safe
    many = pair_geometry(p[None], np.array([rr]))
    nn, valid, bb = stacked(many)
    one = np.ones(1)
    picked = fcca_pieces(one, one, np.zeros((1, 2)), np.zeros((1, 2)), v_max * one, v_max * one, nn, bb, valid,
                         (a - o)[None], scale * one, {"tie_break": "left", "tie_tol": TIE_TOL})  # fmt: skip
    assert bool(picked.safe[0]) == safe == bool(own_optima_safe(many, (a - o)[None], scale * one)[0])


def test_holds_is_the_closure_of_the_outside_of_the_cvo():
    geo = pair_geometry(np.array([3.0, 0.0]), 2.0)
    for v in ([1.0, 0.0], [-1.0, 0.0], [0.3, 2.0], [0.0, 0.0]):
        assert geo.holds(v) == (not geo.contains(v))
    rng = np.random.default_rng(0)
    v = rng.uniform(-2, 2, (200, 2))
    assert np.array_equal(geo.holds(v), ~geo.contains(v))
    assert geo.holds([0.0, 0.0]) and not geo.contains([0.0, 0.0])  # the apex: on the boundary
    assert not geo.holds([1.0, 0.0]) and geo.holds([1.0, 0.0], tol=10.0)
