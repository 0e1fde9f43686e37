"""The quick scale shrinks what runs and nothing else, and never mixes with the full study."""

from pathlib import Path

import pytest

from study.protocol.files import ProtocolFile, load
from study.protocol.plan import build_plan
from study.protocol.scale import scaled
from study.running import simulate, study_path
from study.store import Store, StoreError

ABLATION = Path(__file__).parents[1] / "protocols" / "ch3-ablation-cartpole.toml"


def test_quick_keeps_conditions_and_parameters_and_shrinks_the_plan():
    protocol = load(ABLATION).protocol
    quick = scaled(protocol, "quick")
    assert [c.params for c in quick.conditions] == [c.params for c in protocol.conditions]
    assert quick.analysis.claims == protocol.analysis.claims
    assert quick.participants.simulated == 3 and quick.task.max_steps == 1000
    full_jobs, quick_jobs = build_plan(protocol), build_plan(quick)
    assert {j.condition for j in quick_jobs} == {j.condition for j in full_jobs}
    assert all(j.episodes == 12 for j in quick_jobs)  # 60 / 5
    assert len(quick_jobs) == 3 * len(protocol.conditions)  # 3 participants × 1 run


def test_unknown_scale_lists_the_valid_ones():
    protocol = load(ABLATION).protocol
    with pytest.raises(ValueError, match="valid scales are full, quick"):
        scaled(protocol, "tiny")


ONE_CONDITION = """
[study]
name = "one"
title = "One condition"
seed = 1
[task]
name = "cartpole"
[[conditions]]
id = "coach"
label = "COACH"
learner = "coach"
[[stages]]
kind = "teaching"
runs = 2
episodes = 60
[participants]
simulated = 4
"""


def test_quick_study_has_its_own_file_and_refuses_a_resume_at_another_scale(tmp_path):
    source = ProtocolFile(ONE_CONDITION, "one.toml")
    path = simulate(source, tmp_path, participants=1, progress=False, scale="quick")
    assert path == study_path(source.protocol, tmp_path, "quick") and path.name.endswith("-quick.sqlite")
    store = Store.open(path)
    assert store.meta()["scale"] == "quick" and len(store.episodes()) == 12
    store.close()
    path.rename(study_path(source.protocol, tmp_path))
    with pytest.raises(StoreError, match="started at scale quick, not full"):
        simulate(source, tmp_path, resume=True, progress=False)


def test_quick_runs_at_most_three_participants_when_none_are_given(tmp_path):
    source = ProtocolFile(ONE_CONDITION.replace("episodes = 60", "episodes = 5"), "one.toml")
    store = Store.open(simulate(source, tmp_path, progress=False, scale="quick"))
    assert store.meta()["participants"] == "3"
    assert sorted(set(store.episodes()["participant"])) == ["sub-sim01", "sub-sim02", "sub-sim03"]
    store.close()



def test_quick_scales_the_best_possible_return_with_the_episodes():
    protocol = load(Path(__file__).parents[1] / "protocols" / "ch3-ablation-cartpole.toml").protocol
    assert protocol.analysis.scale == 5000 and protocol.task.make().max_steps == 5000
    quick = scaled(protocol, "quick")
    assert quick.task.max_steps == 1000 and quick.analysis.scale == 1000
