"""SARSA(λ) and the box discretiser: updates worked out by hand, learning Mountain Car (linear and
tabular), batch independence and exact resumption."""

import numpy as np
import pytest
from loop import run_loop

from study.approximators import Boxes, boxes, task_features
from study.interfaces import Step
from study.learners.discrete import tie_order
from study.learners.kernels import action_values, traces_and_weights
from study.learners.sarsa import Sarsa, SarsaParams
from tasks import make_task

ACTIONS = np.array([[-1.0], [0.0], [1.0]])
#: Table 3.1's SARSA(λ) row for Mountain Car.
MOUNTAIN_CAR = dict(make_task("mountaincar").defaults.params["sarsa"])
RANDLOV_BICYCLE = boxes(make_task("bicycle"))


class OneHot:
    """Features that are the observation itself."""

    def __init__(self, n):
        self.n_features = n

    def __call__(self, obs):
        return np.asarray(obs, dtype=float)


def step(obs, next_obs, reward, terminal=False, ended=None):
    """A one-run step; SARSA reads the reward, the next state and the episode flags."""
    ended = terminal if ended is None else ended
    return Step(np.array([obs], float), None, None, np.array([reward], float), np.array([next_obs], float),
                np.array([terminal]), np.array([ended]))


def sarsa(n_features=2, runs=1, max_steps=10, **params):
    learner = Sarsa(SarsaParams(**(MOUNTAIN_CAR | params)), OneHot(n_features), ACTIONS, runs, max_steps)
    for run in range(runs):
        learner.start_episode(run, np.random.default_rng(run))
    return learner


# --- boxes ---------------------------------------------------------------------------------


def test_randlov_boxes_are_the_papers_3456():
    assert RANDLOV_BICYCLE.counts == (6, 4, 6, 6, 4)
    assert RANDLOV_BICYCLE.n_features == 3456
    np.testing.assert_array_equal(RANDLOV_BICYCLE.edges[2], [-0.15, -0.06, 0.0, 0.06, 0.15])


def test_a_state_falls_in_its_box_by_hand():
    # θ = 0.1 in [0, 0.2): box 3 of 6; θ̇ = -3 < -2: box 0 of 4; ω = -0.1 in [-0.15, -0.06): box 1
    # of 6; ω̇ = 0.3 in [0.25, 0.5): box 4 of 6; ω̈ = 2.5 > 2: box 3 of 4.
    # Cell ((((3·4 + 0)·6 + 1)·6 + 4)·4 + 3) = 1771.
    f = RANDLOV_BICYCLE(np.array([[0.1, -3.0, -0.1, 0.3, 2.5], [0.0, 0.0, 0.0, 0.0, 0.0]]))
    assert np.flatnonzero(f[0]).tolist() == [1771]
    # A boundary belongs to the box above it: all zeros is box (3, 2, 3, 3, 2).
    assert np.flatnonzero(f[1]).tolist() == [np.ravel_multi_index((3, 2, 3, 3, 2), (6, 4, 6, 6, 4))]
    np.testing.assert_array_equal(f.sum(axis=1), [1.0, 1.0])


def test_states_beyond_the_outer_edges_fall_in_the_outer_boxes():
    cells = Boxes((np.array([-1.0, 0.0, 1.0]),))
    f = cells(np.array([[-50.0], [-1.0], [0.5], [50.0]]))
    assert f.argmax(axis=1).tolist() == [0, 1, 2, 3]


def test_edges_must_increase():
    with pytest.raises(ValueError, match="increase"):
        Boxes((np.array([0.0, 0.0]),))


# --- updates by hand ---------------------------------------------------------------------


def test_ties_prefer_the_action_closest_to_zero():
    assert tie_order(ACTIONS).tolist() == [1, 0, 2]
    assert tie_order(np.array([[20.0], [10.0], [30.0]])).tolist() == [1, 0, 2]
    learner = sarsa(epsilon=0.0)
    np.testing.assert_array_equal(learner.act(np.array([[1.0, 0.0]])), [[0.0]])


def test_two_sarsa_steps_by_hand():
    learner = sarsa(alpha=0.5, gamma=0.9, trace_decay=0.8, epsilon=0.0)
    assert learner.act(np.array([[1.0, 0.0]]))[0, 0] == 0.0  # all Q = 0: a = 0 (index 1)
    learner.learn(step([1.0, 0.0], [0.0, 1.0], -1.0))
    # δ = -1 + 0.9·0 - 0 = -1; z_1 = f = (1, 0); w_1 = 0.5·(-1)·(1, 0).
    np.testing.assert_allclose(learner.w[0], [[0, 0], [-0.5, 0], [0, 0]])
    # a' in s' = (0, 1): all Q there are 0, so again a = 0, held for the next act.
    assert learner.act(np.array([[0.0, 1.0]]))[0, 0] == 0.0
    learner.learn(step([0.0, 1.0], [1.0, 0.0], -1.0))
    # Q(s, a) = w_1·(0, 1) = 0; in s' = (1, 0), Q = (0, -0.5, 0): a' = -1 (index 0, the tie of 0
    # and 2 goes to the lower index), Q(s', a') = 0. δ = -1.
    # z = 0.9·0.8·(1, 0) = (0.72, 0) in block 1, then z_1 = max(z_1, (0, 1)) = (0.72, 1).
    # w_1 = (-0.5, 0) + 0.5·(-1)·(0.72, 1) = (-0.86, -0.5).
    np.testing.assert_allclose(learner.w[0], [[0, 0], [-0.86, -0.5], [0, 0]])
    np.testing.assert_allclose(learner.z[0], [[0, 0], [0.72, 1.0], [0, 0]])
    assert learner.act(np.array([[1.0, 0.0]]))[0, 0] == -1.0


def test_replacing_and_accumulating_traces_by_hand():
    f = np.array([[0.5, 0.5]])
    for replacing, expected in ((False, 0.72 * 0.5 + 0.5), (True, max(0.72 * 0.5, 0.5))):
        w, z, visited = np.zeros((1, 3, 2)), np.zeros((1, 3, 2)), np.zeros((1, 3), dtype=bool)
        traces_and_weights(w, z, visited, np.array([2]), f, 0.72, replacing, np.array([0.0]))  # z_2 = f
        traces_and_weights(w, z, visited, np.array([2]), f, 0.72, replacing, np.array([2.0]))
        np.testing.assert_allclose(z[0], [[0, 0], [0, 0], [expected, expected]])
        np.testing.assert_allclose(w[0], [[0, 0], [0, 0], [2 * expected, 2 * expected]])  # w += 2·z
        assert visited.tolist() == [[False, False, True]]


def sarsa_update_in_numpy(w, z, current, f, decay, replacing, step):
    """SARSA(λ)'s update over every row, as numpy would write it: the kernel's reference."""
    z *= decay
    runs = np.arange(len(z))
    z[runs, current] = np.maximum(z[runs, current], f) if replacing else z[runs, current] + f
    w += step[:, None, None] * z


@pytest.mark.parametrize("features", [3, 8, 129, 256, 625, 8575])
def test_the_compiled_values_and_updates_equal_numpys_to_the_bit(features):
    rng = np.random.default_rng(features)
    runs, actions = 7, 5
    w = rng.normal(0, 50, (runs, actions, features))
    f = rng.dirichlet(np.ones(features), runs)
    assert np.array_equal(action_values(w, f), (w * f[:, None, :]).sum(axis=-1))
    for replacing in (True, False):
        ours, reference = w.copy(), w.copy()
        z, z_reference = np.zeros_like(w), np.zeros_like(w)
        visited = np.zeros((runs, actions), dtype=bool)
        for _ in range(6):  # an episode's first steps: rows join the visited set one by one
            current, step = rng.integers(actions, size=runs), rng.normal(0, 0.1, runs)
            f = rng.dirichlet(np.ones(features), runs)
            traces_and_weights(ours, z, visited, current, f, 0.95 * 0.9, replacing, step)
            sarsa_update_in_numpy(reference, z_reference, current, f, 0.95 * 0.9, replacing, step)
        assert np.array_equal(ours, reference) and np.array_equal(z, z_reference)
        assert not visited.all()  # the test covers rows left alone


def test_no_bootstrap_beyond_a_terminal_state():
    learner = sarsa(alpha=1.0, gamma=0.9, epsilon=0.0)
    learner.w[0, :, 1] = 10.0  # every Q(s', ·) is 10
    learner.act(np.array([[1.0, 0.0]]))
    learner.learn(step([1.0, 0.0], [0.0, 1.0], -1.0, terminal=True))
    np.testing.assert_allclose(learner.w[0, 1], [-1.0, 10.0])  # δ = -1, not -1 + 9
    truncated = sarsa(alpha=1.0, gamma=0.9, epsilon=0.0)
    truncated.w[0, :, 1] = 10.0
    truncated.act(np.array([[1.0, 0.0]]))
    truncated.learn(step([1.0, 0.0], [0.0, 1.0], -1.0, ended=True))
    np.testing.assert_allclose(truncated.w[0, 1], [8.0, 10.0])  # δ = -1 + 0.9·10


def test_a_new_episode_chooses_afresh():
    learner = sarsa(alpha=1.0, epsilon=0.0)
    learner.w[0, 2, 0] = 1.0  # in state (1, 0), a = +1 is best
    learner.act(np.array([[0.0, 1.0]]))
    learner.learn(step([0.0, 1.0], [0.0, 1.0], 0.0, ended=True))  # the a' held is for (0, 1)
    learner.start_episode(0, np.random.default_rng(1))
    np.testing.assert_array_equal(learner.act(np.array([[1.0, 0.0]])), [[1.0]])
    np.testing.assert_array_equal(learner.z, 0.0)


def test_exploration_uses_the_episode_block_in_order():
    max_steps = 5
    learner = Sarsa(SarsaParams(**(MOUNTAIN_CAR | {"epsilon": 1.0})), OneHot(2), ACTIONS, 1, max_steps)
    learner.start_episode(0, np.random.default_rng(3))
    reference = np.random.default_rng(3)
    reference.random(max_steps + 1)  # the uniforms, drawn first
    expected = reference.integers(3, size=max_steps + 1)
    taken = [learner.act(np.array([[1.0, 0.0]]))[0, 0]]
    for _ in range(3):
        learner.learn(step([1.0, 0.0], [1.0, 0.0], 0.0))
        taken.append(learner.act(np.array([[1.0, 0.0]]))[0, 0])
    np.testing.assert_array_equal(taken, ACTIONS[expected[:4], 0])


def test_table_3_1_values():
    assert MOUNTAIN_CAR == {"trace_decay": 0.9, "alpha": 0.15, "epsilon": 0.01, "gamma": 0.98}
    rows = {name: make_task(name).defaults.params["sarsa"] for name in ("cartpole", "dribbling-1d", "bicycle")}
    assert rows["bicycle"] == {"trace_decay": 0.95, "alpha": 0.5, "epsilon": 0.01, "gamma": 0.99}
    assert rows["cartpole"] == {"trace_decay": 0.95, "alpha": 0.1, "epsilon": 0.02, "gamma": 0.99}
    assert rows["dribbling-1d"] == {"trace_decay": 0.85, "alpha": 0.2, "epsilon": 0.05, "gamma": 0.997}
    for row in rows.values():
        SarsaParams(**row)


# --- learning, batches and resumption -------------------------------------------------------


def mountain_car_boxes():
    """10 × 10 boxes over Mountain Car's state box, as the RBF grid's 10 × 10 centres."""
    return Boxes((np.linspace(-1.2, 0.6, 11)[1:-1], np.linspace(-0.07, 0.07, 11)[1:-1]))


def learn_mountain_car(features, episodes=25, runs=4, **params):
    task = make_task("mountaincar")
    learner = Sarsa(SarsaParams(**(MOUNTAIN_CAR | params)), features, task.discrete_actions, runs, task.max_steps)
    returns, _, _ = run_loop(task, learner, [np.random.default_rng([11, r]) for r in range(runs)], episodes)
    return -returns.mean(axis=0)  # steps to the goal


def test_linear_sarsa_learns_mountain_car():
    steps = learn_mountain_car(task_features(make_task("mountaincar")))
    # Measured: 1,000 steps (the limit) in episode 1, about 240-290 in episodes 21-25.
    assert steps[0] > 900
    assert steps[-5:].mean() < 400


def test_tabular_sarsa_learns_mountain_car_on_boxes():
    steps = learn_mountain_car(mountain_car_boxes())
    # Measured: about 1,000 steps in episode 1, about 280 in episodes 21-25.
    assert steps[0] > 900
    assert steps[-5:].mean() < 450


@pytest.mark.parametrize("features", [task_features(make_task("mountaincar")), mountain_car_boxes()],
                         ids=["rbf", "boxes"])
def test_a_run_is_the_same_alone_and_in_a_batch(features):
    task = make_task("mountaincar", max_steps=150)
    params = SarsaParams(**(MOUNTAIN_CAR | {"epsilon": 0.2}))  # explore often: use the draws
    results = []
    for seeds in ([7], [3, 7, 9]):
        learner = Sarsa(params, features, task.discrete_actions, len(seeds), task.max_steps)
        results.append(run_loop(task, learner, [np.random.default_rng(s) for s in seeds], 4))
    (alone, alone_snaps, _), (batch, batch_snaps, _) = results
    np.testing.assert_array_equal(alone[0], batch[1])
    for a, b in zip(alone_snaps[0], batch_snaps[1]):
        np.testing.assert_array_equal(a["w"], b["w"])
    assert not np.array_equal(batch_snaps[0][-1]["w"], batch_snaps[1][-1]["w"])  # the seeds differ


def test_snapshot_and_restore_continue_identically():
    task = make_task("mountaincar", max_steps=150)
    params = SarsaParams(**(MOUNTAIN_CAR | {"epsilon": 0.2}))
    grid = task_features(task)
    straight = Sarsa(params, grid, task.discrete_actions, 1, task.max_steps)
    returns, snapshots, rng_states = run_loop(task, straight, [np.random.default_rng(5)], 4)
    resumed = Sarsa(params, grid, task.discrete_actions, 1, task.max_steps)
    resumed.restore(0, snapshots[0][1])
    generator = np.random.default_rng()
    generator.bit_generator.state = rng_states[0][1]
    rest, rest_snapshots, _ = run_loop(task, resumed, [generator], 2)
    np.testing.assert_array_equal(rest[0], returns[0, 2:])
    np.testing.assert_array_equal(rest_snapshots[0][-1]["w"], snapshots[0][-1]["w"])


def test_an_optimistic_start_values_every_action_alike_and_still_acts_zero():
    task = make_task("cartpole")
    grid = task_features(task)
    learner = Sarsa(SarsaParams(**(MOUNTAIN_CAR | {"initial_value": 100.0, "epsilon": 0.0})), grid,
                    task.discrete_actions, 2, 10)
    learner.start_episode(0, np.random.default_rng(0))
    learner.start_episode(1, np.random.default_rng(1))
    obs = np.array([[0.3, -0.1, 0.05, 0.2], [-1.0, 0.5, -0.1, -0.3]])
    np.testing.assert_allclose((learner.w * grid(obs)[:, None, :]).sum(axis=-1), 100.0)
    assert learner.act(obs).tolist() == [[0.0], [0.0]]  # ties go to the action nearest 0
