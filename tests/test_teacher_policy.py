"""Chapter 4's simulated teacher follows a policy learned in the same study (P_pt, 4.4.1): the
best run's final policy of a policy-search condition listed before, recorded in the study file."""

from pathlib import Path

import numpy as np
import pytest

from study.protocol.files import ProtocolError, ProtocolFile, parse
from study.protocol.plan import build_plan
from study.running.assembly import condition_features
from study.running.simulate import simulate
from study.running.teacher_policy import teacher_policy
from study.store import Store

TEXT = (Path(__file__).parents[1] / "protocols" / "ch4-fig4-4-hybrids-eta0.toml").read_text() \
    .replace("runs = 50", "runs = 3").replace("episodes = 500", "episodes = 20").replace("simulated = 20", "simulated = 1") \
    .replace("advised_episodes = 50", "advised_episodes = 5").replace("final_window = 50", "final_window = 5") \
    .replace("max_steps = 5000", "max_steps = 100")


def test_the_teacher_follows_the_final_policy_of_the_best_policy_search_run(tmp_path):
    path = simulate(ProtocolFile(TEXT, "p.toml"), tmp_path, progress=False)
    protocol = parse(TEXT)
    store = Store.open(path)
    jobs, ids = build_plan(protocol, 1), store.run_ids()
    policy = teacher_policy(protocol, "ps", jobs, ids, store)
    episodes = store.episodes()
    finals = [episodes[(episodes.condition == "ps") & (episodes.run == r)].episode_return.to_numpy()[-5:].mean()
              for r in range(3)]
    best = next(j for j in jobs if j.condition == "ps" and j.run == int(np.argmax(finals)))
    theta = store.last_snapshot(ids[best.spawn_key])[0]["learner.mean"]
    assert len(set(finals)) == 3  # the runs differ, so the choice means something
    obs = np.random.default_rng(0).uniform(-0.5, 0.5, (7, 4))
    task = protocol.task.make()
    features = condition_features(protocol, protocol.conditions[0], task)
    np.testing.assert_allclose(policy(obs), features(obs) @ theta[:, None])
    store.close()


@pytest.mark.parametrize(("policy", "message"), [
    ('"coach"', "conditions[1].teacher.policy: 'coach' is not a policy-search condition listed before this one "
                "(cem, pibb or pibb-cma); the earlier ones are ps"),
    ('"simu"', "conditions[1].teacher.policy: 'simu' is not a policy-search condition listed before this one "
               "(cem, pibb or pibb-cma); the earlier ones are ps"),
])
def test_the_teachers_policy_must_be_learned_before_it_teaches(policy, message):
    text = TEXT.replace('policy = "ps"', f"policy = {policy}")
    with pytest.raises(ProtocolError) as caught:
        parse(text, "bad.toml")
    assert str(caught.value) == f"bad.toml: {message}"
