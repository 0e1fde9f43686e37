"""A demonstration stage: participants demonstrate a symbol, the same demonstrations in every
condition, and each learner starts from the policy that fits them."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from study.approximators import task_features
from study.approximators.primitives import RIDGE, ridge_regression
from study.protocol.files import ProtocolError, ProtocolFile, parse
from study.protocol.plan import build_plan
from study.running import simulate
from study.running.assembly import build_batch
from study.running.simulate import resume_recorded
from study.store import Store, unpack
from tasks.letters.symbols import dtw_error

PROTOCOLS = Path(__file__).parents[1] / "protocols"

LETTERS = (PROTOCOLS / "example-letters.toml").read_text().replace("simulated = 3", "simulated = 2")
INSTRUCTIONS = '[[stages]]\nkind = "instructions"'


def with_condition(condition: str) -> str:
    """The letters' protocol with one more condition, its table's lines given."""
    return LETTERS.replace(INSTRUCTIONS, f"[[conditions]]\n{condition}\n\n{INSTRUCTIONS}")


TWO_CONDITIONS = with_condition('id = "coach-plain"\nlabel = "COACH without H"\nlearner = "coach"\n'
                                'params = { human_model = "none" }')


def demonstrations(store, participant, condition, what="action"):
    """The participant's recorded demonstrations in a condition, shape (count, T, 2), or the
    observations they were recorded at."""
    runs = store.run_ids()
    run = next(i for key, i in runs.items() if key[0] == participant and key[1] == condition and key[2] == 1)
    episodes = store.episodes_done()[run]
    return np.stack([store.trace(run, e)[what] for e in range(episodes)])


def test_a_participant_demonstrates_the_same_way_in_every_condition_and_participants_differ(tmp_path):
    path = simulate(ProtocolFile(TWO_CONDITIONS, "p.toml"), tmp_path, progress=False)
    store = Store.open(path)
    first, second = (demonstrations(store, 0, c) for c in (0, 1))
    other = demonstrations(store, 1, 0)
    store.close()
    assert first.shape == (5, 100, 2)
    assert np.array_equal(first, second)
    assert not np.allclose(first, other)
    assert not np.allclose(first[0], first[1])  # five different copies


def test_the_learner_starts_from_the_policy_that_fits_the_demonstrations(tmp_path):
    text = LETTERS.replace("episodes = 5\n\n[participants]", "episodes = 1\n\n[participants]")
    path = simulate(ProtocolFile(text, "p.toml"), tmp_path, progress=False)
    protocol = parse(text)
    teaching = [j for j in build_plan(protocol) if j.stage == "teaching"]
    store = Store.open(path)
    ids = store.run_ids()
    batch = build_batch(protocol, teaching, [ids[j.spawn_key] for j in teaching])
    resume_recorded(batch, teaching, store, ids, {ids[j.demonstrations_key]: 5 for j in teaching})  # from the demos
    task = protocol.task.make()
    phases = np.linspace(0, 1, task.max_steps)[:, None]
    for run, job in enumerate(teaching):
        demos = demonstrations(store, job.participant_index, 0).astype(float)
        stacked = task_features(task)(demonstrations(store, job.participant_index, 0, "obs").reshape(-1, 1).astype(float))
        assert np.array_equal(batch.learner.w[run], ridge_regression(stacked, demos.reshape(1, -1, 2), RIDGE)[0])
    store.close()
    # the fitted primitive follows the mean of the last participant's demonstrations, but for the basis' smoothing
    policy = np.array([batch.learner.act(np.full((len(teaching), 1), z))[-1] for z in phases[:, 0]])
    batch.close()
    assert np.abs(policy - demos.mean(axis=0)).max() < 0.05


WITH_PI2 = with_condition('id = "pi2"\nlabel = "PI²"\nlearner = "pi2"\nruns = 3')


def test_an_autonomous_search_after_a_demonstration_stage_starts_from_participant_r_s_demonstrations(tmp_path):
    text = WITH_PI2.replace("episodes = 5\n\n[participants]", "episodes = 1\n\n[participants]")
    protocol = parse(text)
    searches = [j for j in build_plan(protocol) if j.condition == "pi2"]
    assert [j.demonstrations_key for j in searches] == [(0, 0, 1, 0), (1, 0, 1, 0), (0, 0, 1, 0)]  # two participants
    path = simulate(ProtocolFile(text, "p.toml"), tmp_path, progress=False)
    store = Store.open(path)
    ids = store.run_ids()
    batch = build_batch(protocol, searches, [ids[j.spawn_key] for j in searches])
    resume_recorded(batch, searches, store, ids, {})
    features = task_features(protocol.task.make())
    for run, job in enumerate(searches):
        participant = job.demonstrations_key[0]
        demos = demonstrations(store, participant, 0).astype(float)
        stacked = features(demonstrations(store, participant, 0, "obs").reshape(-1, 1).astype(float))
        assert np.array_equal(batch.learner.mean[run], ridge_regression(stacked, demos.reshape(1, -1, 2), RIDGE)[0].ravel())
    store.close()
    batch.close()


def test_a_demonstration_stage_needs_someone_to_demonstrate():
    alone = WITH_PI2.replace('id = "coach"\nlabel = "COACH"\nlearner = "coach"\n', 'id = "pi2-bis"\nlabel = "PI²"\nlearner = "pi2"\nruns = 2\n')
    with pytest.raises(ProtocolError, match="a demonstration stage needs a condition with participants"):
        parse(alone)


@pytest.mark.parametrize("change, message", [
    (('name = "letters-3dof"', 'name = "cartpole"'), "cartpole writes no symbol"),
    (('symbol = "a"\n', ''), None),
    (('name = "letters-3dof"\nsymbol = "a"', 'name = "cartpole"'), "cartpole has no path a participant can demonstrate"),
    (('learner = "coach"', 'learner = "teleoperation"'), "teleoperation cannot start from demonstrations"),
    (('learner = "coach"', 'learner = "sarsa"\nruns = 2\nparams = { alpha = 0.1, gamma = 1.0, epsilon = 0.0, '
                           'trace_decay = 0.9 }'), "sarsa cannot start from demonstrations"),
    (('kind = "demonstration"\nepisodes = 5', 'kind = "demonstration"\nepisodes = 5\nruns = 2'),
     "a demonstration stage has one run"),
    (('symbol = "a"', 'symbol = "q"'), "unknown symbol 'q'"),
])
def test_a_demonstration_stage_needs_a_path_to_copy_and_learners_that_imitate(change, message):
    text = LETTERS.replace(*change)
    if message is None:
        assert parse(text).task.make().symbol == "a"  # the task's own symbol
        return
    with pytest.raises(ProtocolError, match=message):
        parse(text)


def test_the_demonstration_stage_comes_before_the_learning_stages():
    teaching_first = LETTERS.replace('''[[stages]]
kind = "demonstration"
episodes = 5
''', '').replace('''[participants]''', '''[[stages]]
kind = "demonstration"
episodes = 5

[participants]''')
    with pytest.raises(ProtocolError, match="the demonstration stage comes before every practice and teaching stage"):
        parse(teaching_first)


MORE_DEMOS = (with_condition('id = "demos"\nlabel = "More demonstrations"\nlearner = "imitation"\nepisodes = 6')
              + "\n[record]\nsnapshot_every = 1\n")  # the fit after every episode is read below


def test_more_demonstrations_fit_every_demonstration_so_far_after_each_episode(tmp_path):
    path = simulate(ProtocolFile(MORE_DEMOS, "p.toml"), tmp_path, progress=False)
    store = Store.open(path)
    ids, protocol = store.run_ids(), parse(MORE_DEMOS)
    task = protocol.task.make()
    features = task_features(task)
    run = ids[(0, 1, 2, 0)]  # participant 0, condition "demos", the teaching stage
    stage_obs = demonstrations(store, 0, 1, "obs").reshape(-1, 1).astype(float)
    stage_demos = demonstrations(store, 0, 1).reshape(-1, 2).astype(float)
    obs, actions = [stage_obs], [stage_demos]
    for episode in range(6):
        snapshot = store.db.execute("SELECT state FROM snapshots WHERE run_id = ? AND episode = ?",
                                    (run, episode)).fetchone()
        assert snapshot is not None
        obs.append(task.demonstration_obs)
        actions.append(store.trace(run, episode)["feedback"].astype(float))  # the one after the episode
        f = features(np.concatenate(obs))
        fitted = np.linalg.solve(f.T @ f + RIDGE * np.eye(f.shape[1]), f.T @ np.concatenate(actions)).T
        # the learner fitted the demonstration in float64, the trace keeps it in float32
        assert np.allclose(unpack(snapshot[0])["learner.w"], fitted, atol=1e-6)
    store.close()


def test_a_demonstration_stage_may_demonstrate_another_symbol_for_policy_reuse(tmp_path):
    reuse = LETTERS.replace('symbol = "a"', 'symbol = "2"').replace('kind = "demonstration"\nepisodes = 5',
                                                                   'kind = "demonstration"\nepisodes = 5\nsymbol = "z"')
    path = simulate(ProtocolFile(reuse, "p.toml"), tmp_path, progress=False)
    store = Store.open(path)
    demos = demonstrations(store, 0, 0).astype(float)
    store.close()
    task = parse(reuse).task.make()
    z = parse(reuse).demonstrated_task().reference
    assert task.symbol == "2" and dtw_error(demos.mean(axis=0), z) < dtw_error(demos.mean(axis=0), task.reference)
    with pytest.raises(ProtocolError, match="unknown symbol 'q'"):
        parse(reuse.replace('symbol = "z"', 'symbol = "q"'))
    with pytest.raises(ProtocolError, match="'symbol' is a demonstration stage's"):
        parse(reuse.replace('kind = "teaching"', 'kind = "teaching"\nsymbol = "z"'))


def test_the_report_of_a_writing_study_draws_the_strokes_over_the_symbol(tmp_path):
    from reports.build import build_report

    path = simulate(ProtocolFile(MORE_DEMOS, "p.toml"), tmp_path, progress=False)
    page = build_report(path)
    drawn = pd.read_csv(page.parent / "figures" / "strokes.csv")
    assert "strokes.svg" in page.read_text()
    assert list(dict.fromkeys(drawn["panel"])) == ["reference", "a demonstration", "COACH, stroke 1", "COACH, stroke 5",
                                                  "More demonstrations, stroke 1", "More demonstrations, stroke 6"]
    assert (drawn.groupby("panel").size() == 100).all()


def test_a_writing_study_without_demonstrations_draws_its_strokes_and_names_its_basis(tmp_path):
    from reports.build import build_report

    plain = LETTERS.replace('''[[stages]]
kind = "demonstration"
episodes = 5
''', '')
    page = build_report(simulate(ProtocolFile(plain, "p.toml"), tmp_path, progress=False))
    drawn = pd.read_csv(page.parent / "figures" / "strokes.csv")
    assert list(dict.fromkeys(drawn["panel"])) == ["reference", "COACH, stroke 1", "COACH, stroke 5"]
    assert "a ProMP basis of the phase" in page.read_text()
