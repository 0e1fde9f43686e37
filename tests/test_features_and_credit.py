"""RBF features and the credit assigner, checked against values worked out by hand."""

import re

import numpy as np
import pytest

from study.approximators import RBFGrid, task_features
from study.approximators.rbf import gaussian_memberships, tensor_product
from study.credit import History, credits, delay_spec, delay_steps
from tasks import make_task


def test_default_grids_have_the_thesis_sizes():
    sizes = {name: task_features(make_task(name)).n_features
             for name in ("cartpole", "cartpole-centred", "mountaincar", "dribbling-1d", "bicycle", "pendulum-swingup",
                          "inverted-wedge")}
    assert sizes == {"cartpole": 256, "cartpole-centred": 256, "mountaincar": 100, "dribbling-1d": 30,
                     "bicycle": 8575, "pendulum-swingup": 400, "inverted-wedge": 625}


def test_memberships_by_hand():
    grid = RBFGrid((np.array([0.0, 1.0]), np.array([0.0, 2.0, 4.0])))
    f = grid(np.array([[0.0, 2.0]]))[0]
    # Dimension 0 at its first centre, σ = 1: memberships ∝ (1, e^-1/2).
    m0 = np.array([1.0, np.exp(-0.5)]) / (1 + np.exp(-0.5))
    # Dimension 1 at its middle centre, σ = 2: ∝ (e^-1/2, 1, e^-1/2).
    m1 = np.array([np.exp(-0.5), 1.0, np.exp(-0.5)]) / (1 + 2 * np.exp(-0.5))
    np.testing.assert_allclose(f, np.outer(m0, m1).ravel())


def test_features_sum_to_one_and_stay_finite_far_outside_the_grid():
    obs = np.array([[0.0, 0.0, 0.0, 0.0], [2.4, 50.0, -0.2, -300.0], [1e6, -1e6, 1e6, -1e6]])
    f = task_features(make_task("cartpole"))(obs)
    assert np.isfinite(f).all()
    np.testing.assert_allclose(f.sum(axis=1), 1.0)
    assert f[2].max() == pytest.approx(1.0)  # far away, all weight on the nearest corner


@pytest.mark.parametrize("delay", ["tamer-uniform", "tamer-gamma"])
@pytest.mark.parametrize("period", [0.02, 0.004, 1 / 30])
def test_credits_over_the_window_sum_to_about_one(delay, period):
    assert credits(delay, period).sum() == pytest.approx(1.0, abs=2e-3)


def test_uniform_credits_by_hand():
    # U(0.2, 0.6) s at T = 0.02 s: steps 10..29 back, each 0.02/0.4 = 0.05.
    c = credits("tamer-uniform", 0.02)
    assert np.flatnonzero(c).tolist() == list(range(10, 30))
    np.testing.assert_allclose(c[10:30], 0.05)


@pytest.mark.parametrize("delay", ["tamer-uniform", "tamer-gamma"])
def test_window_in_steps_grows_with_the_step_rate(delay):
    one = np.count_nonzero(credits(delay, 0.02))
    five = np.count_nonzero(credits(delay, 0.02 / 5))
    assert five == pytest.approx(5 * one, rel=0.02)


def test_no_delay_credits_the_current_step():
    assert credits("none", 0.02).tolist() == [1.0]
    assert delay_steps("none", 0.02, np.array([0.3, 0.9])).tolist() == [0, 0]


def test_sampled_delays_follow_the_credits():
    period = 0.02
    c = credits("tamer-gamma", period)
    d = delay_steps("tamer-gamma", period, np.random.default_rng(0).random(200_000))
    frequencies = np.bincount(d, minlength=len(c)) / len(d)
    np.testing.assert_allclose(frequencies, c, atol=3e-3)


def test_unknown_delay_lists_the_valid_names():
    with pytest.raises(ValueError, match="tamer-uniform"):
        credits("tamer", 0.02)


def test_the_history_credits_recalls_and_forgets_per_run():
    history = History(2, 4, x=())
    for value in (1.0, 2.0, 3.0):
        history.push(x=np.array([value, 10 * value]))
    credit = np.array([0.5, 0.0, 0.3, 0.2])
    # 3 steps pushed: k = 0, 1, 2 are 3, 2, 1; k = 3 reaches before the first step, which holds 0.
    np.testing.assert_allclose(history.credited("x", credit), [0.5 * 3 + 0.3 * 1, 10 * (0.5 * 3 + 0.3 * 1)])
    np.testing.assert_array_equal(history.recall("x", np.array([1, 2])), [2.0, 10.0])
    np.testing.assert_array_equal(history.seen(np.array([2, 3])), [True, False])
    np.testing.assert_allclose(history.credit_in_episode(credit), [0.8, 0.8])
    history.start_episode(1)  # run 1 forgets: nothing of its earlier episode is credited or recalled
    history.push(x=np.array([4.0, 40.0]))
    np.testing.assert_allclose(history.credited("x", credit), [0.5 * 4 + 0.3 * 2 + 0.2 * 1, 0.5 * 40])
    np.testing.assert_array_equal(history.seen(np.array([1, 1])), [True, False])
    np.testing.assert_allclose(history.credit_in_episode(credit), [1.0, 0.5])



def test_parametric_delays_match_their_named_twins_and_fit_by_hand():
    """A spec with the parameters of a named density credits as the name does; a log-normal's
    median splits its credit in half."""
    assert np.allclose(credits("uniform(low=0.2, high=0.6)", 0.02), credits("tamer-uniform", 0.02))
    assert np.allclose(credits("gamma(shape=2, scale=0.28)", 0.01), credits("tamer-gamma", 0.01))
    c = credits(delay_spec("lognormal", median=0.4, sigma=0.3), 0.02)
    assert c[:20].sum() == pytest.approx(0.5, abs=1e-9)  # the median 0.4 s is the edge of step 20


@pytest.mark.parametrize("spec, says", [("lognormal(0.3)", "is not name=number"),
                                        ("gamma(shape=2)", "gamma takes shape, scale"),
                                        ("uniform(low=0.6, high=0.2)", "low < high"),
                                        ("weibull(k=1)", "unknown delay density")])
def test_a_bad_parametric_delay_says_what_is_wrong(spec, says):
    with pytest.raises(ValueError, match=re.escape(says)):
        credits(spec, 0.02)


@pytest.mark.parametrize("sizes", [[3], [6, 2], [4, 4, 4, 4], [5, 5, 7, 7, 7], [20, 20]])
def test_the_compiled_tensor_product_equals_numpys_broadcast_products_to_the_bit(sizes):
    rng = np.random.default_rng(len(sizes))
    for runs in (1, 50):
        memberships = [rng.dirichlet(np.ones(k), runs) for k in sizes]
        expected = np.ones((runs, 1))
        for m in memberships:  # the products as numpy broadcasts them, dimension by dimension
            expected = (expected[:, :, None] * m[:, None, :]).reshape(runs, -1)
        assert np.array_equal(tensor_product(memberships), expected)


def features_in_numpy(grid: RBFGrid, obs: np.ndarray) -> np.ndarray:
    """Each dimension's memberships by gaussian_memberships, multiplied as numpy broadcasts them."""
    out = np.ones((len(obs), 1))
    for d, (centres, width) in enumerate(zip(grid.centres, grid.widths)):
        m = gaussian_memberships(obs[:, d], centres, width)
        out = (out[:, :, None] * m[:, None, :]).reshape(len(obs), -1)
    return out


@pytest.mark.parametrize("sizes", [[2], [4, 4, 4, 4], [3, 9, 5], [130, 2], [7, 5, 5, 7, 7]])
def test_the_compiled_grid_features_equal_numpys_memberships_and_products_to_the_bit(sizes):
    rng = np.random.default_rng(sum(sizes))
    grid = RBFGrid(tuple(np.linspace(-rng.uniform(0.1, 5), rng.uniform(0.1, 5), k) for k in sizes))
    for runs in (1, 50):
        obs = rng.normal(0, 3, (runs, len(sizes)))
        assert np.array_equal(grid(obs), features_in_numpy(grid, obs))
    obs[0, 0] = np.nan  # a diverged state: NaN features, as numpy's
    assert np.array_equal(grid(obs), features_in_numpy(grid, obs), equal_nan=True)
    assert np.isnan(grid(obs)[0]).all() and not np.isnan(grid(obs)[1:]).any()


@pytest.mark.parametrize("length, shape", [(1, (3,)), (12, (256,)), (30, ()), (7, (2, 3))])
def test_the_compiled_credited_sum_equals_numpys_broadcast_to_the_bit(length, shape):
    rng = np.random.default_rng(length)
    history = History(4, length, x=shape)
    for _ in range(length + 5):
        history.push(x=rng.normal(0, 100, (4, *shape)))
    credit = rng.random(length) * (rng.random(length) < 0.6)
    credit[0] = 0.3  # at least one step credited
    k = np.flatnonzero(credit)
    weights = credit[k].reshape(1, -1, *[1] * len(shape))
    assert np.array_equal(history.credited("x", credit), (weights * history.back("x", k)).sum(axis=1))


@pytest.mark.parametrize("shape", [(), (4,), (2, 3)])
def test_recall_gathers_each_runs_delayed_value_as_numpys_fancy_index(shape):
    rng = np.random.default_rng(len(shape))
    history = History(6, 9, x=shape)
    for _ in range(13):
        history.push(x=rng.normal(size=(6, *shape)))
    delay = rng.integers(0, 9, 6)
    expected = history.rows["x"][np.arange(6), (history.t - delay) % history.length]
    assert np.array_equal(history.recall("x", delay), expected) and history.recall("x", delay).shape == (6, *shape)


def test_recall_of_several_delays_a_run_gathers_each_as_one_delay_does():
    rng = np.random.default_rng(5)
    history = History(4, 9, x=(2,))
    for _ in range(11):
        history.push(x=rng.normal(size=(4, 2)))
    delays = rng.integers(0, 9, (4, 3))
    together = history.recall("x", delays)
    assert together.shape == (4, 3, 2)
    assert all(np.array_equal(together[:, k], history.recall("x", delays[:, k])) for k in range(3))
    assert history.recall("x", np.zeros((4, 0), dtype=int)).shape == (4, 0, 2)
