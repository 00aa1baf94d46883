"""Catmull-Rom spline matrix: passes through its knots, has the right shape, is linear in the knots."""

import numpy as np
import pytest

from landscape_gym.objectives.splines import catmull_rom_matrix, knot_times


@pytest.mark.parametrize(("n_knots", "n_steps"), [(2, 2), (3, 5), (4, 10), (5, 17), (7, 100), (100, 100)])
def test_passes_through_knots_and_count(n_knots, n_steps):
    m = catmull_rom_matrix(n_knots, n_steps)
    assert m.shape == (n_steps, n_knots)
    rng = np.random.default_rng(n_knots * 1000 + n_steps)
    knots = rng.normal(size=n_knots)
    actions = m @ knots
    assert actions.shape == (n_steps,)
    times = knot_times(n_knots, n_steps)
    # A knot that sits on an integer step is reproduced exactly at that step.
    on_grid = np.isclose(times, np.round(times))
    assert on_grid[0] and on_grid[-1]
    np.testing.assert_allclose(actions[np.round(times[on_grid]).astype(int)], knots[on_grid], atol=1e-12)


def test_knots_equal_steps_is_identity():
    np.testing.assert_allclose(catmull_rom_matrix(6, 6), np.eye(6), atol=1e-12)


def test_linear_and_reproduces_constants_and_lines():
    m = catmull_rom_matrix(4, 10)
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(2, 4))
    np.testing.assert_allclose(m @ (2.0 * a - 3.0 * b), 2.0 * (m @ a) - 3.0 * (m @ b), atol=1e-12)
    np.testing.assert_allclose(m @ np.ones(4), np.ones(10), atol=1e-12)  # weights sum to 1
    # Interior segments of a uniform Catmull-Rom spline reproduce a straight line through the knots:
    # knots at t = 0, 3, 6, 9 with values t give value t in the middle segment (steps 3..6).
    line = m @ np.array([0.0, 3.0, 6.0, 9.0])
    np.testing.assert_allclose(line[3:7], [3.0, 4.0, 5.0, 6.0], atol=1e-12)


def test_midpoint_value_by_hand():
    # Middle knot 1, others 0, 5 steps: knot spacing 2, step 1 is s = 1/2 of segment 0, whose weights for
    # (p0=k0, p1=k0, p2=k1, p3=k2) are 0.5(-s³+2s²-s), 0.5(3s³-5s²+2), 0.5(-3s³+4s²+s), 0.5(s³-s²).
    s = 0.5
    expected = 0.5 * (-3 * s**3 + 4 * s**2 + s)
    assert catmull_rom_matrix(3, 5)[1, 1] == pytest.approx(expected)


@pytest.mark.parametrize(("n_knots", "n_steps", "match"), [
    (1, 5, "`n_knots` should be an int >= 2"),
    (6, 5, r"`n_knots` should be <= `n_steps` \(5\)"),
    (3.0, 5, "`n_knots` should be an int >= 2. Received 3.0"),
    (2, 1, "`n_steps` should be an int >= 2"),
])
def test_bad_sizes(n_knots, n_steps, match):
    with pytest.raises(ValueError, match=match):
        catmull_rom_matrix(n_knots, n_steps)
