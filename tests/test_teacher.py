"""The simulated corrective teacher: (3.18), (4.7), (4.8), delays, alternation and satisfaction."""

import numpy as np
import pytest

from study.participants.teachers import (
    CorrectiveTeacher,
    EffectorTeacher,
    TeacherModel,
    _attended,
    cap_alternation,
)


def oracle(obs):
    return obs[:, :1]  # P_T(s) = s_0: easy to reason about


def teacher(runs=1, period=0.02, max_steps=1000, **model):
    return CorrectiveTeacher(TeacherModel(**model), oracle, 1, 1, runs, period, max_steps)


def run_episode(t, rng, episode, obs, actions):
    t.start_episode(0, rng, episode)
    return np.array([t.feedback(o[None, :], a[None, :])[0, 0] for o, a in zip(obs, actions)])


def test_always_attentive_teacher_gives_the_sign_of_the_error():
    t = teacher(feedback_probability=1.0)
    t.start_episode(0, np.random.default_rng(0), 0)
    obs = np.array([[0.5], [0.5], [-0.2]])
    actions = np.array([[0.1], [0.9], [-0.2]])
    assert [t.feedback(o[None], a[None])[0, 0] for o, a in zip(obs, actions)] == [1.0, -1.0, 0.0]


def test_feedback_probability_starts_at_epsilon_and_decays_by_episode():
    t = teacher(max_steps=20_000)
    rng = np.random.default_rng(1)
    obs, actions = np.ones((20_000, 1)), np.zeros((20_000, 1))
    given = [np.mean(run_episode(t, rng, k, obs, actions) != 0) for k in (0, 10)]
    assert given[0] == pytest.approx(0.5, abs=0.01)
    assert given[1] == pytest.approx(0.5 * 0.95**10, abs=0.01)


def test_mistakes_flip_the_sign_with_probability_eta():
    t = teacher(feedback_probability=1.0, mistake_probability=0.2, max_steps=20_000)
    h = run_episode(t, np.random.default_rng(2), 0, np.ones((20_000, 1)), np.zeros((20_000, 1)))
    assert np.mean(h == -1) == pytest.approx(0.2, abs=0.01)


def test_a_delayed_teacher_judges_the_state_it_saw_earlier():
    # U(0.2, 0.6) s at 0.02 s per step: the judged step is 10 to 29 steps back.
    t = teacher(feedback_probability=1.0, delay="tamer-uniform", max_steps=200)
    steps = 200
    obs = np.zeros((steps, 1))
    obs[50] = 1.0  # only step 50 deserves "more"
    h = run_episode(t, np.random.default_rng(3), 0, obs, np.zeros((steps, 1)))
    assert set(np.flatnonzero(h)) <= set(range(60, 80))
    assert np.count_nonzero(h) > 0


def test_delay_is_in_wall_clock_seconds():
    slow = teacher(delay="tamer-uniform", period=0.02)
    fast = teacher(delay="tamer-uniform", period=0.004)
    assert fast.seen.length == 5 * slow.seen.length


def test_alternation_cap_drops_quick_reversals():
    t = teacher(feedback_probability=1.0, min_alternation_s=0.1, period=0.02)
    obs = np.zeros((12, 1))
    actions = np.array([[-1], [1], [1], [1], [1], [1], [-1], [-1], [-1], [-1], [-1], [1]], dtype=float)
    h = run_episode(t, np.random.default_rng(4), 0, obs, actions)
    # A reversal is allowed 0.1 s (5 steps) after the last correction of the other sign.
    assert h.tolist() == [1, 0, 0, 0, 0, -1, 0, 0, 0, 0, 1, 0]


def test_satisfied_teacher_stops_for_good():
    t = teacher(feedback_probability=1.0, satisfied_return=100.0, satisfied_episodes=2)
    rng = np.random.default_rng(5)
    for episode_return in (150, 50, 150, 150):
        t.start_episode(0, rng, 0)
        assert t.feedback(np.ones((1, 1)), np.zeros((1, 1)))[0, 0] == 1
        t.end_episode(0, episode_return)
    t.end_episode(0, 0.0)  # a bad episode later does not bring it back
    t.start_episode(0, rng, 0)
    assert t.feedback(np.ones((1, 1)), np.zeros((1, 1)))[0, 0] == 0


def test_a_run_gets_the_same_feedback_alone_or_in_a_batch():
    steps = 300
    rng_obs = np.random.default_rng(6)
    obs, actions = rng_obs.normal(size=(3, steps, 1)), rng_obs.normal(size=(3, steps, 1))
    batch = teacher(runs=3, delay="tamer-gamma", mistake_probability=0.1)
    for r in range(3):
        batch.start_episode(r, np.random.default_rng([7, r]), 0)
    together = np.stack([batch.feedback(obs[:, i], actions[:, i])[:, 0] for i in range(steps)], axis=1)
    alone = teacher(delay="tamer-gamma", mistake_probability=0.1)
    alone.start_episode(0, np.random.default_rng([7, 2]), 0)
    single = [alone.feedback(obs[2:, i], actions[2:, i])[0, 0] for i in range(steps)]
    np.testing.assert_array_equal(together[2], single)


def test_rate_cap_spaces_feedback_by_its_interval_in_seconds_and_restarts_each_episode():
    # Always attentive, always wrong by the same sign: feedback at every allowed step. 0.1 s is
    # 5 steps at 50 Hz and 25 steps at 250 Hz.
    for period, gap in ((0.02, 5), (0.004, 25)):
        t = teacher(period=period, feedback_probability=1.0, feedback_decay=1.0, min_interval_s=0.1)
        rng = np.random.default_rng(0)
        for episode in range(2):
            h = run_episode(t, rng, episode, np.ones((100, 1)), np.zeros((100, 1)))
            assert list(np.flatnonzero(h)) == list(range(0, 100, gap))


def drift(obs, action):
    """A hand-checkable internal model: s_0 grows by 0.1 per step, whatever the action."""
    return obs + 0.1


def anticipating(**model):
    return CorrectiveTeacher(TeacherModel(feedback_probability=1.0, **model), oracle, 1, 1, 1, 0.02, 100,
                             forward=drift)


def test_no_anticipation_gives_exactly_the_reactive_teachers_feedback_and_draws():
    rng_obs = np.random.default_rng(8)
    obs, actions = rng_obs.normal(size=(300, 1)), rng_obs.normal(size=(300, 1))
    model = dict(delay="tamer-uniform", mistake_probability=0.1, min_alternation_s=0.15)
    rngs = np.random.default_rng(9), np.random.default_rng(9)
    old = run_episode(teacher(max_steps=300, **model), rngs[0], 0, obs, actions)
    new = CorrectiveTeacher(TeacherModel(anticipation_s=0.0, prediction_spread=0.5, **model), oracle, 1, 1, 1,
                            0.02, 300, forward=drift)
    np.testing.assert_array_equal(run_episode(new, rngs[1], 0, obs, actions), old)
    assert rngs[0].random() == rngs[1].random()  # the generator is left where it was


def test_an_anticipating_teacher_judges_the_state_it_predicts():
    # P_T(s) = s_0 = -0.3 now and the action is 0: "less". 0.1 s ahead is 5 steps of the model,
    # s_0 = -0.3 + 5·0.1 = 0.2: "more".
    obs, action = np.array([[-0.3]]), np.zeros((1, 1))
    reactive, ahead = anticipating(), anticipating(anticipation_s=0.1)
    for t in (reactive, ahead):
        t.start_episode(0, np.random.default_rng(0), 0)
    assert reactive.feedback(obs, action)[0, 0] == -1.0
    assert ahead.feedback(obs, action)[0, 0] == 1.0


def test_the_prediction_error_grows_as_the_square_root_of_the_horizon():
    for seconds, steps in ((0.02, 1), (0.32, 16)):
        t = CorrectiveTeacher(TeacherModel(anticipation_s=seconds, prediction_spread=0.1), oracle, 1, 1, 1, 0.02,
                              20_000, forward=drift)
        t.start_episode(0, np.random.default_rng(10), 0)
        assert t.error[0].std() == pytest.approx(0.1 * np.sqrt(steps), rel=0.03)


def test_an_anticipating_teacher_is_reproducible_from_its_seed():
    rng_obs = np.random.default_rng(11)
    obs, actions = rng_obs.normal(size=(200, 1)), rng_obs.normal(size=(200, 1))
    model = dict(anticipation_s=0.4, prediction_spread=0.2, delay="tamer-uniform", feedback_probability=0.5)
    runs = [run_episode(CorrectiveTeacher(TeacherModel(**model), oracle, 1, 1, 1, 0.02, 200, forward=drift),
                        np.random.default_rng(12), 0, obs, actions) for _ in range(2)]
    np.testing.assert_array_equal(*runs)
    assert np.count_nonzero(runs[0]) > 0


def test_an_anticipating_teacher_without_a_model_is_refused():
    with pytest.raises(ValueError, match="needs the task's internal model"):
        CorrectiveTeacher(TeacherModel(anticipation_s=0.4), oracle, 1, 1, 1, 0.02, 100)


def test_a_teacher_with_a_noticeable_error_ignores_smaller_ones():
    # The action range [-1, 1] spans 2: a quarter of it is 0.5. Errors of 0.3 and exactly 0.5
    # pass unseen, 0.6 either way is corrected.
    t = CorrectiveTeacher(TeacherModel(feedback_probability=1.0, noticeable_error=0.25), oracle, 1, 1, 1, 0.02, 10,
                          action_span=np.array([2.0]))
    obs = np.zeros((4, 1))
    h = run_episode(t, np.random.default_rng(0), 0, obs, np.array([[-0.3], [0.5], [-0.6], [0.6]]))
    assert h.tolist() == [0, 0, 1, -1]


def test_a_noticeable_error_needs_an_action_range_and_an_effector_teacher_refuses_it():
    with pytest.raises(ValueError, match="fraction of the action range"):
        teacher(noticeable_error=0.25)
    with pytest.raises(ValueError, match="watches its effector"):
        EffectorTeacher(TeacherModel(noticeable_error=0.25), oracle, oracle, 1, 1, 1, 0.02, 10, channels=1)


def test_move_and_wait_judges_only_states_after_its_last_feedback():
    # A fixed delay of 5 steps (uniform on [0.10, 0.12) s at 50 Hz covers step 5 only), always
    # attentive and always wrong the same way: feedback at step 5 about step 0, then none until the
    # state judged is at or after step 5, i.e. step 10, then 15, …
    t = teacher(feedback_probability=1.0, delay="uniform(low=0.1, high=0.1199)", wait_for_effect=True, max_steps=30)
    h = run_episode(t, np.random.default_rng(0), 0, np.ones((30, 1)), np.zeros((30, 1)))
    assert list(np.flatnonzero(h)) == [5, 10, 15, 20, 25]
    without = teacher(feedback_probability=1.0, delay="uniform(low=0.1, high=0.1199)", max_steps=30)
    assert list(np.flatnonzero(run_episode(without, np.random.default_rng(0), 0, np.ones((30, 1)),
                                           np.zeros((30, 1))))) == list(range(5, 30))


def batch_feedback(t, obs, actions, seeds, episode=0):
    """Feedback (B, steps) of a batch on observations and actions (B, steps, 1), each run's
    generator seeded by its own seed."""
    for r, seed in enumerate(seeds):
        t.start_episode(r, np.random.default_rng(seed), episode)
    return np.stack([t.feedback(obs[:, i], actions[:, i])[:, 0] for i in range(obs.shape[1])], axis=1)


DIFFERENT = [
    TeacherModel(feedback_probability=0.3, feedback_decay=0.9, mistake_probability=0.1, delay="tamer-gamma",
                 min_alternation_s=0.15, anticipation_s=0.1, prediction_spread=0.2, burst_probability=0.5),
    TeacherModel(feedback_probability=0.8, delay="lognormal(median=0.3, sigma=0.2)", min_interval_s=0.1,
                 fatigue_delay=0.1, fatigue_mistakes=0.02),
]


def test_each_run_of_a_batch_with_its_own_model_gets_what_a_batch_of_one_with_that_model_gets():
    steps = 300
    rng_obs = np.random.default_rng(13)
    obs, actions = rng_obs.normal(size=(2, steps, 1)), rng_obs.normal(size=(2, steps, 1))
    session = (np.array([4, 7]), np.array([8, 11]))
    together = CorrectiveTeacher(DIFFERENT, oracle, 1, 1, 2, 0.02, steps, forward=drift, session=session)
    both = batch_feedback(together, obs, actions, seeds=(14, 15), episode=2)
    for r, model in enumerate(DIFFERENT):
        alone = CorrectiveTeacher(model, oracle, 1, 1, 1, 0.02, steps, forward=drift,
                                  session=(session[0][r : r + 1], session[1][r : r + 1]))
        np.testing.assert_array_equal(both[r], batch_feedback(alone, obs[r : r + 1], actions[r : r + 1], (14 + r,), 2)[0])
    assert np.count_nonzero(both[0]) and np.count_nonzero(both[1])


def test_one_model_for_the_batch_and_the_same_model_for_every_run_are_the_same_teacher():
    rng_obs = np.random.default_rng(16)
    obs, actions = rng_obs.normal(size=(3, 200, 1)), rng_obs.normal(size=(3, 200, 1))
    model = DIFFERENT[0]
    shared = CorrectiveTeacher(model, oracle, 1, 1, 3, 0.02, 200, forward=drift)
    each = CorrectiveTeacher([model] * 3, oracle, 1, 1, 3, 0.02, 200, forward=drift)
    np.testing.assert_array_equal(batch_feedback(shared, obs, actions, (1, 2, 3)),
                                  batch_feedback(each, obs, actions, (1, 2, 3)))


def always_more(steps):
    """Observations and actions that deserve "more" at the first step and nothing after."""
    obs = np.zeros((1, steps, 1))
    obs[0, 0] = 1.0
    return obs, np.zeros((1, steps, 1))


def test_a_burst_repeats_the_key_at_each_press_the_rate_cap_allows_until_a_draw_fails():
    # Attentive, 0.1 s between presses (5 steps): the first press at step 0, then repeats at
    # 5, 10, ... while the burst's uniforms at those steps stay below 0.7.
    t = CorrectiveTeacher(TeacherModel(feedback_probability=1.0, min_interval_s=0.1, burst_probability=0.7),
                          oracle, 1, 1, 1, 0.02, 100)
    h = batch_feedback(t, *always_more(100), seeds=(17,))[0]
    u = t.burst_u[0, 5::5, 0]
    repeats = int(np.argmax(u >= 0.7))
    assert repeats > 0  # this seed repeats at least once
    assert list(np.flatnonzero(h)) == list(range(0, 5 * repeats + 1, 5))
    assert set(h[h != 0]) == {1.0}


def test_bursts_repeat_a_geometric_number_of_times():
    t = CorrectiveTeacher(TeacherModel(feedback_probability=1.0, burst_probability=0.6), oracle, 1, 1, 1, 0.02, 60)
    rng = np.random.default_rng(18)
    obs, actions = always_more(60)
    repeats = []
    for episode in range(3000):
        t.start_episode(0, rng, 0)
        h = np.array([t.feedback(obs[:, i], actions[:, i])[0, 0] for i in range(60)])
        repeats.append(np.count_nonzero(h) - 1)
    assert np.mean(repeats) == pytest.approx(0.6 / 0.4, rel=0.06)  # mean p/(1-p), sd ≈ 1.9/√3000


def test_no_bursts_and_no_fatigue_leave_the_feedback_and_the_generator_as_they_were():
    rng_obs = np.random.default_rng(19)
    obs, actions = rng_obs.normal(size=(1, 300, 1)), rng_obs.normal(size=(1, 300, 1))
    model = dict(delay="tamer-uniform", mistake_probability=0.1, min_interval_s=0.1)
    rngs = np.random.default_rng(20), np.random.default_rng(20)
    old = CorrectiveTeacher(TeacherModel(**model), oracle, 1, 1, 1, 0.02, 300)
    new = CorrectiveTeacher(TeacherModel(burst_probability=0.0, fatigue_delay=0.0, fatigue_mistakes=0.0, **model),
                            oracle, 1, 1, 1, 0.02, 300, session=(np.array([30]), np.array([40])))
    for t, rng in zip((old, new), rngs):
        t.start_episode(0, rng, 3)
    np.testing.assert_array_equal(*[[t.feedback(obs[:, i], actions[:, i])[0, 0] for i in range(300)] for t in (old, new)])
    assert rngs[0].random() == rngs[1].random()


def test_fatigue_makes_mistakes_grow_with_the_session_up_to_a_half():
    session = (np.array([3]), np.array([10]))
    t = CorrectiveTeacher(TeacherModel(feedback_probability=1.0, feedback_decay=1.0, fatigue_mistakes=0.05),
                          oracle, 1, 1, 1, 0.02, 20_000, session=session)
    rng = np.random.default_rng(21)
    for episode, eta in ((0, 0.15), (2, 0.25), (6, 0.45)):  # the session's episodes 3, 5 and 9
        t.start_episode(0, rng, episode)
        assert t.flip[0].mean() == pytest.approx(eta, abs=0.01)
    tired = CorrectiveTeacher(TeacherModel(fatigue_mistakes=0.05), oracle, 1, 1, 1, 0.02, 20_000,
                              session=(np.array([30]), np.array([31])))
    tired.start_episode(0, rng, 0)
    assert tired.flip[0].mean() == pytest.approx(0.5, abs=0.01)


def test_fatigue_lengthens_the_reaction_delay_by_its_fraction_per_session_episode():
    # A delay of 0.2-0.21 s is 10 steps at 0.02 s; at the session's 4th episode (n = 4) with
    # 0.25 per episode it is twice that: 20 steps.
    model = TeacherModel(feedback_probability=1.0, delay="uniform(low=0.2, high=0.21)", fatigue_delay=0.25)
    obs = np.zeros((1, 100, 1))
    obs[0, 50] = 1.0
    for start, lag in ((0, 10), (4, 20)):
        t = CorrectiveTeacher(model, oracle, 1, 1, 1, 0.02, 100, session=(np.array([start]), np.array([start + 1])))
        h = batch_feedback(t, obs, np.zeros((1, 100, 1)), seeds=(22,))[0]
        assert list(np.flatnonzero(h)) == [50 + lag]


def test_the_compiled_caps_and_attention_equal_numpys_where_element_by_element():
    rng = np.random.default_rng(11)
    runs, channels, steps = 40, 2, 30
    h = rng.choice([-1.0, 0.0, 1.0], (runs, channels))
    last_sign, last_time = rng.choice([-1.0, 0.0, 1.0], (runs, channels)), rng.choice([-np.inf, 0.3, 0.5, 0.58], (runs, channels))
    last_time[0] = np.inf  # nothing compares after it
    now, gap, interval = np.full((runs, 1), 0.6), rng.choice([0.0, 0.1], (runs, 1)), rng.choice([0.0, 0.05], (runs, 1))
    since = now - last_time + 1e-9  # cap_alternation as numpy wrote it
    too_soon = ((h == -last_sign) & (since < gap)) | (since < interval)
    capped = np.where(too_soon, 0.0, h)
    expected = capped, np.where(capped != 0, capped, last_sign), np.where(capped != 0, now, last_time)
    for ours, theirs in zip(cap_alternation(h, last_sign, last_time, now, gap, interval), expected):
        assert np.array_equal(ours, theirs) and np.array_equal(np.signbit(ours), np.signbit(theirs))
    given, flip = rng.random(runs) < 0.5, rng.random((runs, steps, channels)) < 0.3
    t, wait, judged = rng.integers(0, steps, runs), rng.random((runs, 1)) < 0.5, rng.choice([0.2, 0.55], runs)
    signs = h * given[:, None]  # the teacher's attention, mistakes and waiting as numpy wrote them
    signs = np.where(flip[np.arange(runs), t], -signs, signs)
    signs = np.where(wait & (judged[:, None] < last_time - 1e-9), 0.0, signs)
    ours = _attended(h, given, flip, t, wait, judged, last_time)
    assert np.array_equal(ours, signs) and np.array_equal(np.signbit(ours), np.signbit(signs))  # -0.0 as numpy's
