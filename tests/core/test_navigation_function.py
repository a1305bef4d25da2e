import numpy as np
import pytest

from nfvs_drake.core.navigation_function import ImageBounds, NavigationFunction

K_PAPER = [10, 10, 10, 18, 13, 15, 10, 10]
GOAL = np.array([130.0, 380.0, 390.0, 367.0, 400.0, 126.0, 143.0, 114.0])


@pytest.fixture
def nav():
    return NavigationFunction(GOAL, K_PAPER, kappa=8.0, bounds=ImageBounds(0, 512, 0, 512))


def test_zero_only_at_goal_and_positive_elsewhere(nav):
    assert nav.value(GOAL) == 0.0
    np.testing.assert_allclose(nav.gradient(GOAL), 0.0, atol=1e-15)
    rng = np.random.default_rng(0)
    for _ in range(200):
        p = rng.uniform(1, 511, size=8)
        assert 0.0 < nav.value(p) < 1.0


def test_gradient_matches_finite_differences(nav):
    rng = np.random.default_rng(1)
    for _ in range(100):
        p = rng.uniform(5, 507, size=8)
        g = nav.gradient(p)
        fd = np.zeros(8)
        for j in range(8):
            e = np.zeros(8)
            e[j] = 1e-4
            fd[j] = (nav.value(p + e) - nav.value(p - e)) / 2e-4
        np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-12)
        value, grad = nav.value_and_gradient(p)
        assert value == nav.value(p)
        np.testing.assert_array_equal(grad, g)


@pytest.mark.parametrize("kappa", [1.0, 2.5, 8.0])
def test_tends_to_one_at_every_image_border(kappa):
    """φ increases monotonically toward each border and 1 + φ̄ = 1/(1 − φ) blows up like
    dist^(−1/κ) (C.4), so φ → 1; for κ = 8 that is too slow to reach 0.999 in floating point."""
    nav = NavigationFunction(GOAL, K_PAPER, kappa=kappa)
    dists = [10.0, 1.0, 1e-3, 1e-6, 1e-9]
    for j in range(8):
        for edge, sign in ((0.0, 1.0), (512.0, -1.0)):
            values = []
            for dist in dists:
                p = GOAL.copy()
                p[j] = edge + sign * dist
                values.append(nav.value(p))
            assert np.all(np.diff(values) > 0)
            growth = (1 / (1 - values[-1])) / (1 / (1 - values[2]))  # from 1e-3 px to 1e-9 px
            assert growth > 0.5 * (1e6) ** (2.0 / (2 * kappa))  # φ̄ ∝ f² ∝ dist^(−1/κ)
            if kappa <= 2.5:
                assert values[-1] > 0.999


def test_outside_the_image_raises_a_clear_error(nav):
    p = GOAL.copy()
    p[3] = 600.0
    with pytest.raises(ValueError, match="border"):
        nav.value(p)
    with pytest.raises(ValueError, match="NaN"):
        nav.gradient(np.full(8, np.nan))


def test_bad_parameters_raise():
    with pytest.raises(ValueError, match="positive definite"):
        NavigationFunction(GOAL, [1, 1, 1, 1, 1, 1, 1, -1])
    with pytest.raises(ValueError, match="κ"):
        NavigationFunction(GOAL, K_PAPER, kappa=0)
    with pytest.raises(ValueError, match="inside"):
        NavigationFunction(np.full(8, 600.0), K_PAPER)
    with pytest.raises(ValueError):
        ImageBounds(10, 5, 0, 1)
