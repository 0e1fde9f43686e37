"""Evaluation stages: each teaching run's final policy, frozen and unadvised, from every scenario."""

import numpy as np
from records import evaluated

from study.protocol.files import ProtocolFile
from study.running import simulate
from study.store import Store, unpack

#: Every evaluated episode's policy is read below: every snapshot is kept.
PROTOCOL = evaluated(3, "snapshot_every = 1", evaluations=6, participants=1)


def test_evaluation_freezes_the_final_policy_and_records_the_measures_per_scenario(tmp_path):
    path = simulate(ProtocolFile(PROTOCOL, "eval.toml"), tmp_path, progress=False)
    store = Store.open(path)
    episodes, metrics = store.episodes(), store.metrics()
    snapshots = dict(((r, e), unpack(s)) for r, e, s in store.db.execute("SELECT run_id, episode, state FROM snapshots"))
    runs = dict(store.db.execute("SELECT run_id, stage || run FROM runs"))
    ids = {label: run_id for run_id, label in runs.items()}
    starts = [store.trace(ids["evaluation0"], episode)["obs"][0] for episode in range(6)]
    store.close()
    evaluation = episodes[episodes["stage"] == "evaluation"]
    assert len(evaluation) == 2 * 6 and (evaluation["corrections"] == 0).all()  # nobody advises
    assert set(metrics["name"]) == {"dribbling_time", "fault_time_percent", "increased_distance_percent", "scored"}
    assert len(metrics) == 4 * 2 * 6
    for run in (0, 1):
        taught = snapshots[(ids[f"teaching{run}"], 2)]["learner.w"]
        for episode in range(6):  # the policy never changes while it is evaluated
            np.testing.assert_array_equal(snapshots[(ids[f"evaluation{run}"], episode)]["learner.w"], taught)
    # Episodes cycle through the three scenarios of Figure 3.7: 0 and 3 start alike, 0 and 1 do not.
    np.testing.assert_array_equal(starts[0], starts[3])
    assert not np.array_equal(starts[0], starts[1])
