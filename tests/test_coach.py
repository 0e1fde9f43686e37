"""COACH's updates worked out by hand, its ablations, and learning on the tasks."""

import numpy as np
import pytest
from loop import run_loop

from study.approximators import task_features
from study.credit import credits
from study.interfaces import Step
from study.learners.coach import Coach, CoachParams
from study.learners.kernels import add_outer, human_model_step
from study.participants.teachers import CorrectiveTeacher, TeacherModel
from tasks import control_period, make_task


def told(h):
    """The step a correction h was given in; COACH reads only the signal."""
    return Step(obs=None, action=None, signal=h, reward=None, next_obs=None, terminal=None, ended=None)


class OneHot:
    """Features that are the observation itself: a state s_a is one feature, as in Figure 3.2."""

    def __init__(self, n):
        self.n_features = n

    def __call__(self, obs):
        return obs


def coach(n_features=2, runs=1, weights=(1.0,), **params):
    return Coach(CoachParams(**({"e": (0.5,), "beta": 0.35} | params)), OneHot(n_features), np.array(weights), runs)


def test_full_coach_update_by_hand():
    learner = coach(e=(0.5,), beta=0.35, bias=0.5)
    f = np.array([[0.6, 0.4]])
    assert learner.act(f)[0, 0] == 0.0
    learner.learn(told(np.array([[1.0]])))
    # v = 0.35 (1 - 0) f; H = v·f = 0.35 · 0.52 = 0.182; α = 0.182 + 0.5; Δw = α · 0.5 · f.
    h_after = 0.35 * (0.6**2 + 0.4**2)
    np.testing.assert_allclose(learner.v[0, 0], 0.35 * f[0])
    np.testing.assert_allclose(learner.w[0, 0], (h_after + 0.5) * 0.5 * f[0])
    # A second, opposite correction: H's error is -1 - H.
    learner.act(f)
    learner.learn(told(np.array([[-1.0]])))
    v1 = 0.35 * f[0]
    v2 = v1 + 0.35 * (-1 - v1 @ f[0]) * f[0]
    w2 = (h_after + 0.5) * 0.5 * f[0] + (abs(v2 @ f[0]) + 0.5) * 0.5 * -1 * f[0]
    np.testing.assert_allclose(learner.w[0, 0], w2)


def test_basic_coach_is_algorithm_3_1():
    learner = coach(e=(2.0,), bias=0.3, human_model="none", credit="none")
    f = np.array([[1.0, 0.0]])
    learner.act(f)
    learner.learn(told(np.array([[-1.0]])))
    np.testing.assert_allclose(learner.w[0, 0], [-0.3 * 2.0, 0.0])  # Δw = α · h·e · f
    assert not learner.v.any()


def test_alpha_max_scales_the_rate_and_alpha_clip_bounds_it():
    # H = 1 after the update, so |H| + bias = 1.5: α_max multiplies it (3.2.3), alpha_clip bounds it.
    for option, alpha in ({"alpha_max": 0.6}, 0.9), ({"alpha_clip": 0.6}, 0.6), ({}, 1.5):
        learner = coach(e=(1.0,), beta=1.0, bias=0.5, **option)
        learner.act(np.array([[1.0, 0.0]]))
        learner.learn(told(np.array([[1.0]])))
        np.testing.assert_allclose(learner.w[0, 0, 0], alpha)


def steps_to_reach(learner, target):
    s = np.array([[1.0, 0.0]])
    for step in range(1, 100):
        learner.act(s)
        learner.learn(told(np.array([[1.0]])))
        if learner.act(s)[0, 0] >= target:
            return step
    return None


def test_figure_3_2_adaptive_rate_reaches_the_target_in_fewer_steps():
    adaptive = steps_to_reach(coach(e=(1.0,), beta=0.35, bias=0.5), 6.0)
    constant = steps_to_reach(coach(e=(1.0,), beta=0.35, bias=0.5, human_model="none"), 6.0)
    assert constant == 12  # 0.5 per step
    assert adaptive < constant - 3


def test_averaged_h_is_the_same_in_every_state():
    learner = coach(e=(1.0,), beta=0.5, bias=0.1, human_model="average")
    learner.act(np.array([[1.0, 0.0]]))
    learner.learn(told(np.array([[1.0]])))  # H̄ = 0.5 after one correction in state 0
    learner.act(np.array([[0.0, 1.0]]))
    learner.learn(told(np.array([[1.0]])))  # state 1 already gets α = |0.75| + 0.1
    np.testing.assert_allclose(learner.w[0, 0], [0.6, 0.85])


def test_credit_goes_to_the_features_of_earlier_steps():
    learner = coach(n_features=3, weights=(0.0, 0.25, 0.75), e=(1.0,), human_model="none", bias=1.0)
    for f in np.eye(3):
        learner.act(f[None, :])
    learner.learn(told(np.array([[1.0]])))  # now at step 3: 0.25 to step 2, 0.75 to step 1
    np.testing.assert_allclose(learner.w[0, 0], [0.75, 0.25, 0.0])


def test_credit_does_not_cross_an_episode_boundary():
    learner = coach(n_features=2, weights=(0.5, 0.5), e=(1.0,), human_model="none", bias=1.0)
    learner.act(np.array([[1.0, 0.0]]))
    learner.start_episode(0, None)
    learner.act(np.array([[0.0, 1.0]]))
    learner.learn(told(np.array([[1.0]])))
    np.testing.assert_allclose(learner.w[0, 0], [0.0, 0.5])


def test_multidimensional_corrections_move_only_their_dimension():
    learner = coach(e=(0.5, 2.0), human_model="none", bias=1.0)
    f = np.array([[1.0, 0.0]])
    learner.act(f)
    learner.learn(told(np.array([[0.0, -1.0]])))
    np.testing.assert_allclose(learner.act(f), [[0.0, -2.0]])
    learner.learn(told(np.array([[1.0, 1.0]])))
    np.testing.assert_allclose(learner.act(f), [[0.5, 0.0]])


def test_runs_in_a_batch_learn_independently_and_snapshots_restore_exactly():
    learner = coach(runs=2, e=(1.0,))
    learner.act(np.array([[1.0, 0.0], [0.0, 1.0]]))
    learner.learn(told(np.array([[1.0], [0.0]])))
    assert learner.w[1].sum() == 0 and learner.v[1].sum() == 0
    fresh = coach(runs=2, e=(1.0,))
    fresh.restore(1, learner.snapshot(0))
    np.testing.assert_array_equal(fresh.w[1], learner.w[0])
    np.testing.assert_array_equal(fresh.v[1], learner.v[0])


def teach(task_name, episodes, runs=4, human_model="state", max_steps=None, delay="none"):
    """Mean return per episode of COACH taught by the thesis's simulated teacher, through the step loop."""
    task = make_task(task_name, **({"max_steps": max_steps} if max_steps else {}))
    period = control_period(task)
    params = CoachParams(**task.defaults.params["coach"], human_model=human_model)
    learner = Coach(params, task_features(task), credits(delay, period), runs)
    teacher = CorrectiveTeacher(TeacherModel(delay=delay), task.oracle, task.obs_dim, task.action_dim, runs,
                                period, task.max_steps)
    returns, _, _ = run_loop(task, learner, [np.random.default_rng([5, r]) for r in range(runs)], episodes, teacher)
    return returns.mean(axis=0)


def test_coach_learns_to_balance_the_cartpole():
    curve = teach("cartpole", episodes=25, max_steps=1000)
    assert curve[:3].mean() < 200  # it starts knowing nothing
    assert curve[-3:].mean() >= 900


def test_coach_learns_mountain_car():
    curve = teach("mountaincar", episodes=8)
    # The oracle itself needs about 80 steps; P = 0 would never leave the valley (-1000).
    assert curve[-3:].mean() > -120


def test_per_state_step_moves_the_corrected_action_by_alpha_times_e():
    # f = (0.5, 0.5): a plain step moves P(s) by α·e·‖f‖² = 0.5·2·0.5 = 0.5; the per-state step
    # divides by ‖f‖² = 0.5, so P(s) moves by α·e = 1.0 exactly.
    f = np.array([[0.5, 0.5]])
    for per_state, moved in ((False, 0.5), (True, 1.0)):
        learner = coach(e=(2.0,), bias=0.5, human_model="none", credit="none", per_state_step=per_state)
        learner.act(f)
        learner.learn(told(np.array([[1.0]])))
        assert learner.act(f)[0, 0] == pytest.approx(moved)


def test_per_state_steps_near_the_episode_start_move_the_action_by_alpha_times_e():
    # Credit 0.25 on each of the steps 2 to 5 back. At the episode's 3rd step only the step 2 back
    # is in the episode: f_cred = 0.25·f, and a step divided by ‖f_cred‖² alone would move P by
    # α·e/0.25 = 1.0. The per-state step moves it by α·e = 0.25, there and once the whole window
    # is in the episode.
    f = np.array([[1.0, 0.0]])
    for steps_before in (2, 7):
        learner = coach(weights=(0.0, 0.0, 0.25, 0.25, 0.25, 0.25), e=(1.0,), bias=0.25, human_model="none",
                        per_state_step=True)
        for _ in range(steps_before + 1):
            learner.act(f)
        learner.learn(told(np.array([[1.0]])))
        assert learner.act(f)[0, 0] == pytest.approx(0.25)



@pytest.mark.parametrize("features", [4, 256, 625])
def test_the_compiled_human_model_and_policy_steps_equal_numpys_to_the_bit(features):
    rng = np.random.default_rng(features)
    runs, channels = 9, 2
    v, w = rng.normal(0, 3, (runs, channels, features)), rng.normal(0, 3, (runs, channels, features))
    f = rng.dirichlet(np.ones(features), runs)
    h = rng.choice([-1.0, 0.0, 1.0], (runs, channels))
    given, beta, scale = h != 0, 0.3, rng.normal(size=(runs, channels))
    error = given * (h - (v * f[:, None, :]).sum(axis=-1))  # (3.8) as numpy broadcasts it
    v_numpy = v + (beta * error)[:, :, None] * f[:, None, :]
    prediction = human_model_step(v, f, h, given, beta)
    assert np.array_equal(v, v_numpy) and np.array_equal(prediction, (v_numpy * f[:, None, :]).sum(axis=-1))
    w_numpy = w + scale[:, :, None] * f[:, None, :]
    add_outer(w, scale, f)
    assert np.array_equal(w, w_numpy)
