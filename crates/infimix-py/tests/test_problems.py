"""Problem: the built-in problems by name, their classes, and a search on them."""

import pickle

import numpy as np
import pytest

from infimix import Optimizer, Problem


def test_himmelblau_is_maximised_and_has_four_optima():
    p = Problem("himmelblau")
    assert p.dim == 2
    np.testing.assert_array_equal(p.lb, [-6.0, -6.0])
    np.testing.assert_array_equal(p.ub, [6.0, 6.0])
    optima = p.known_optima()
    assert optima is not None and optima.shape == (4, 2)
    assert np.all(np.abs(p(optima)) < 1e-10)
    # Reward = minus Himmelblau's function.
    assert p([0.0, 0.0]) == pytest.approx(-(11.0**2 + 7.0**2))
    assert p.solution_class([3.0, 2.0]) is None


def test_robot_tasks_have_named_classes():
    via2 = Problem("via-obstacle:2")
    assert via2.dim == 20
    optima = via2.known_optima()
    assert optima is not None
    names = sorted(str(via2.solution_class(x)) for x in optima)
    assert names == ["left-left", "left-right", "right-left", "right-right"]
    assert np.max(via2(optima)) == pytest.approx(via2.best_value)


def test_dp_reps_finds_both_elbows_of_the_arm():
    p = Problem("arm-reach")
    opt = Optimizer(p, seed=0, maximize=True)
    result = opt.optimize(p)
    assert sorted(str(p.solution_class(x)) for x in result.x) == ["elbow down", "elbow up"]
    optima = p.known_optima()
    assert optima is not None
    for q in optima:
        assert np.min(np.linalg.norm(result.x - q, axis=1)) < 1e-3


def test_pickles_by_name():
    p = pickle.loads(pickle.dumps(Problem("cec2013:4")))
    assert p.name == "cec2013:4" and p.dim == 2


def test_bad_names_and_shapes_are_value_errors():
    with pytest.raises(ValueError, match="unknown problem"):
        Problem("no-such-problem")
    p = Problem("himmelblau")
    with pytest.raises(ValueError, match="3 columns"):
        p(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="dimension 2"):
        p.solution_class([1.0, 2.0, 3.0])
