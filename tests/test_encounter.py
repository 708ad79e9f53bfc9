import numpy as np
import pytest

import cca_opt
from cca_opt import Encounter, ProblemError
from cca_opt.pair.encounter import paper_encounter
from cca_opt.pair.evaluation import own_optima
from cca_opt.pair.geometry import cvo
from cca_opt.pair.sampling import random_encounter

GOOD = dict(p_a=[0, 0], p_b=[5, 0], v_a=[1, 0], v_b=[-1, 0], r_a=0.0, r_b=np.pi)


def test_defaults_are_table1():
    e = Encounter(**GOOD)
    assert (e.radius_a, e.radius_b, e.v_max_a, e.v_max_b, e.w_v, e.w_e) == (1.0, 1.0, 1.0, 1.0, 1.0, 1.0)


def test_accepts_lists_tuples_arrays_and_stores_readonly_floats():
    e = Encounter(p_a=(0, 0), p_b=np.array([5, 0]), v_a=[1, 0], v_b=(-1, 0), r_a=0, r_b=3)
    for name in ("p_a", "p_b", "v_a", "v_b"):
        arr = getattr(e, name)
        assert arr.dtype == float and arr.shape == (2,)
        with pytest.raises(ValueError):
            arr[0] = 1.0
    assert isinstance(e.r_a, float)


def test_immutable():
    e = Encounter(**GOOD)
    with pytest.raises(AttributeError):
        e.r_a = 1.0


@pytest.mark.parametrize(
    "field,value,fragment",
    [
        ("p_a", [np.nan, 0], "finite"),
        ("p_b", [np.inf, 0], "finite"),
        ("v_a", [0, -np.inf], "finite"),
        ("v_b", [1, 2, 3], "shape"),
        ("p_a", [[0, 0]], "shape"),
        ("p_a", "ab", "2-vector"),
        ("p_a", [True, False], "numbers"),  # booleans and texts are no coordinates, though NumPy reads them so
        ("v_b", np.array(["1", "0"]), "numbers"),
        ("v_a", [1 + 1j, 0], "numbers"),  # and complex ones, whose imaginary part NumPy would drop with a warning
        ("p_b", None, "shape"),
        ("r_a", np.nan, "finite"),
        ("r_b", "north", "real number"),
        ("r_b", True, "real number"),
        ("radius_a", 0.0, "> 0"),
        ("radius_b", -1.0, "> 0"),
        ("v_max_a", 0.0, "> 0"),
        ("v_max_b", np.inf, "finite"),
        ("w_v", -0.1, ">= 0"),
        ("w_e", 0.0, "> 0"),
        ("w_e", np.nan, "finite"),
    ],
)
def test_bad_field_raises_problem_error_naming_it(field, value, fragment):
    with pytest.raises(ProblemError) as info:
        Encounter(**{**GOOD, field: value})
    msg = str(info.value)
    assert field in msg and fragment in msg
    assert isinstance(info.value, ValueError) and isinstance(info.value, cca_opt.CCAError)


def test_w_v_zero_allowed():
    assert Encounter(**GOOD, w_v=0.0).w_v == 0.0


def test_swapped_exchanges_roles_and_is_an_involution():
    e = Encounter(**GOOD, radius_a=0.5, v_max_b=2.0)
    s = e.swapped()
    assert np.array_equal(s.p_a, e.p_b) and np.array_equal(s.v_b, e.v_a)
    assert (s.r_a, s.radius_b, s.v_max_a) == (e.r_b, e.radius_a, e.v_max_b)
    assert s.swapped() == e and hash(s.swapped()) == hash(e)
    assert s != e


def test_replace_validates():
    e = Encounter(**GOOD)
    assert e.replace(r_a=1.0).r_a == 1.0
    with pytest.raises(ProblemError, match="radius_a"):
        e.replace(radius_a=-2)


def test_to_dict_round_trip():
    e = Encounter(**GOOD, w_v=2.0)
    assert Encounter(**e.to_dict()) == e


def test_paper_encounter_meets_at_origin():
    e = paper_encounter(np.pi / 2, distance=10.0)
    # both robots reach the origin after distance / v_max seconds
    assert np.allclose(e.p_a + 10 * e.v_a, 0) and np.allclose(e.p_b + 10 * e.v_b, 0)
    assert e.r_b == np.pi / 2
    with pytest.raises(ProblemError, match="distance"):
        paper_encounter(1.0, distance=0.0)
    with pytest.raises(ProblemError, match=r"radians.*np.radians\(90\) = 1.5708"):  # degrees, likely
        paper_encounter(90)
    with pytest.raises(ProblemError, match="v_max must be a real number, got 'fast'"):
        paper_encounter(1.0, v_max="fast")
    assert paper_encounter(-2 * np.pi + 0.1).r_b == -2 * np.pi + 0.1  # any angle of one turn either way


@pytest.mark.parametrize("collision", [True, False])
def test_random_encounter_collision_flag(collision):
    rng = np.random.default_rng(1)
    for _ in range(50):
        e = random_encounter(rng, collision=collision)
        a, b = own_optima(e)
        assert bool(cvo(e).contains(a - b)) is collision
