"""Protocol files: the shipped ones are valid; each kind of bad file gets one clear message."""

from pathlib import Path

import pytest

from reports.chapter import CHAPTERS
from reports.claims import METRICS as CLAIM_METRICS
from study.protocol.files import ProtocolError, load, parse
from study.protocol.plan import build_plan, condition_order, williams_rows
from tasks import TASKS

PROTOCOLS = sorted(Path(__file__).parents[1].joinpath("protocols").glob("*.toml"))
QUICK = Path(__file__).parents[1] / "protocols" / "example-quick.toml"


@pytest.mark.parametrize("path", PROTOCOLS, ids=lambda p: p.name)
def test_shipped_protocols_are_valid(path):
    protocol = load(path).protocol
    assert build_plan(protocol)


def test_every_chapter_experiment_has_its_protocol_named_as_its_study():
    names = {p.stem for p in PROTOCOLS}
    assert sorted(CHAPTERS) == [3, 4, 5]
    assert {name for chapter in CHAPTERS.values() for _, name in chapter.experiments} | {"example-quick"} <= names
    for path in PROTOCOLS:
        assert load(path).protocol.study.name == path.stem


def problem(old, new):
    """The single error message for the quick protocol with ``old`` replaced by ``new``."""
    text = QUICK.read_text()
    assert old in text
    with pytest.raises(ProtocolError) as caught:
        parse(text.replace(old, new, 1), "bad.toml")
    lines = str(caught.value).splitlines()
    assert len(lines) == 1, lines
    return lines[0]


def test_missing_key():
    assert problem("seed = 2024\n", "") == "bad.toml: study.seed: required key is missing"


def test_wrong_type():
    message = problem("seed = 2024", 'seed = "abc"')
    assert message.startswith("bad.toml: study.seed: expected a valid integer") and message.endswith("got 'abc'")


def test_unknown_task_names_the_valid_ones():
    message = problem('name = "cartpole"', 'name = "cartpol"')
    choices = " or ".join([", ".join(repr(t) for t in list(TASKS)[:-1]), repr(list(TASKS)[-1])])
    assert message == f"bad.toml: task.name: expected one of {choices}, got 'cartpol' (did you mean 'cartpole'?)"


def test_unknown_learner_names_the_valid_ones():
    message = problem('learner = "coach"', 'learner = "tamr"')
    assert message == ("bad.toml: conditions[0].learner: expected one of 'coach', 'tamer', 'actamer', 'sarsa', "
                       "'sarsa-tabular', 'coach-hybrid', 'teleoperation', 'cem', 'pibb', 'pibb-cma', 'pi2', "
                       "'imitation', 'seq-coach-ps', 'simu-coach-ps' or 'pi2-coach', got 'tamr' (did you mean 'tamer'?)")


def test_a_learners_unknown_parameter_lists_that_learners_parameters():
    message = problem('learner = "coach"\n', 'learner = "sarsa"\nruns = 2\nparams = { lambda = 0.9 }\n')
    assert message.startswith("bad.toml: conditions[0].params.lambda: unknown key; valid keys here: alpha, epsilon")


def test_an_autonomous_learner_needs_its_runs_and_takes_no_teacher():
    assert problem('learner = "coach"\n', 'learner = "sarsa"\n') == "bad.toml: conditions[0].runs: required key is missing"
    message = problem('learner = "coach"\n', 'learner = "sarsa"\nruns = 2\nteacher = { delay = "none" }\n')
    assert message.startswith("bad.toml: conditions[0].teacher: unknown key")


def test_gestures_carry_no_teleoperation():
    message = problem('learner = "coach"\n', 'learner = "teleoperation"\ninterface = "gesture"\n')
    assert message == ("bad.toml: conditions[0]: gestures carry corrections or evaluations, not teleoperation; "
                       "use the keyboard or a gamepad")


def test_value_out_of_range():
    message = problem("feedback_probability = 0.5", "feedback_probability = 1.5")
    assert message == "bad.toml: participants.teacher.feedback_probability: expected less than or equal to 1, got 1.5"


def test_toml_syntax_error_gives_the_line():
    message = problem("[task]", "[task")
    assert message.startswith("bad.toml: TOML syntax error:") and "line" in message


def test_misspelt_key_suggests_the_right_one():
    message = problem("max_steps = 1000", "max_step = 1000")
    assert message == "bad.toml: task.max_step: unknown key (did you mean 'max_steps'?); valid keys here: max_steps, name, speed, symbol"


def test_unknown_parameter_of_a_learner():
    message = problem('params = { human_model = "none" }', 'params = { human_modle = "none" }')
    assert "conditions[1].params.human_modle: unknown key (did you mean 'human_model'?)" in message


def test_duplicate_condition_ids():
    assert "condition ids must be unique" in problem('id = "coach-no-h"', 'id = "coach"')


def test_learning_stage_without_episodes():
    assert "a teaching stage needs 'episodes'" in problem("episodes = 20\n", "")


def test_claim_about_an_unknown_condition_names_the_key():
    assert problem('condition = "coach-no-h"', 'condition = "coach-nope"') == (
        "bad.toml: analysis.claims[0].condition: 'coach-nope' is not a condition (did you mean 'coach-no-h'?); "
        "the conditions are coach, coach-no-h, coach-average-h")
    assert problem('reference = "coach"\nscale', 'reference = "sarsa"\nscale').startswith(
        "bad.toml: analysis.reference: 'sarsa' is not a condition")


@pytest.mark.parametrize("path", PROTOCOLS, ids=lambda p: p.name)
def test_the_plan_is_counted_as_it_is_built(path):
    protocol = load(path).protocol
    jobs = build_plan(protocol, 3)
    assert protocol.planned(3) == (len(jobs), sum(j.episodes for j in jobs))


def test_claims_are_checked_against_the_reports_metrics():
    text = QUICK.read_text()
    with pytest.raises(ProtocolError) as caught:
        parse(text.replace('metric = "criterion_ratio"', 'metric = "criterion_ration"', 1), "bad.toml", CLAIM_METRICS)
    assert str(caught.value) == ("bad.toml: analysis.claims[0]: metric 'criterion_ration' is not a claim metric (did you "
                                 f"mean 'criterion_ratio'?); valid metrics are {', '.join(CLAIM_METRICS)}")
    with pytest.raises(ProtocolError, match=r"analysis.claims\[1\]: a criterion_ratio claim needs thesis_value"):
        parse(text.replace("thesis_value = 2.0", ""), "bad.toml", CLAIM_METRICS)
    parse(text.replace('metric = "criterion_ratio"', 'metric = "criterion_ration"', 1))  # without them, unchecked


LONE_CONDITION = """[study]
name = "lone"
title = "t"
seed = 1
[task]
name = "{task}"
[[conditions]]
id = "c"
label = "C"
learner = "{learner}"
{runs}
[[stages]]
kind = "teaching"
episodes = 5
[participants]
simulated = 1
"""


@pytest.mark.parametrize("task, learner, message", [
    ("cartpole-centred", "tamer", "conditions[0].params.alpha: required key is missing; tamer needs alpha, and the task "
                                  "cartpole-centred has no default for it (Table 3.1's rows); write it in the condition's params"),
    ("cartpole-centred", "sarsa", "conditions[0].params.trace_decay: required key is missing; sarsa needs trace_decay, "
                                  "and the task cartpole-centred has no default for it"),
    ("mountaincar", "sarsa-tabular", "conditions[0] (sarsa-tabular on mountaincar): sarsa-tabular needs the task's boxes, "
                                     "and mountaincar has none"),
    ("cartpole", "coach-hybrid", "conditions[0] (coach-hybrid on cartpole): coach-hybrid runs on dribbling-3d only"),
])
def test_a_default_the_task_lacks_names_the_task_the_learner_and_the_setting(task, learner, message):
    text = LONE_CONDITION.format(task=task, learner=learner, runs="runs = 1" if learner.startswith("sarsa") else "")
    with pytest.raises(ProtocolError) as caught:
        parse(text, "bad.toml")
    assert message in str(caught.value).splitlines()[0]


def test_a_task_without_a_feature_map_is_refused_for_a_learner_that_needs_one(monkeypatch):
    from tasks.base import LearningDefaults
    from tasks.cartpole import CartPole

    monkeypatch.setattr(CartPole, "defaults", LearningDefaults(params={"coach": {"e": (0.5,), "beta": 0.35}}))
    with pytest.raises(ProtocolError, match=r"conditions\[0\] \(coach on cartpole\): coach needs a feature map, and "
                                            r"cartpole has no default one; give the protocol a \[features\] table"):
        parse(LONE_CONDITION.format(task="cartpole", learner="coach", runs=""), "bad.toml")


def test_an_anticipating_teacher_on_a_task_without_an_internal_model_is_refused():
    text = LONE_CONDITION.format(task="bicycle", learner="coach", runs="") + "[participants.teacher]\nanticipation_s = 0.4\n"
    with pytest.raises(ProtocolError) as caught:
        parse(text, "bad.toml")
    assert str(caught.value).splitlines() == [
        "bad.toml: conditions[0].teacher.anticipation_s: bicycle has no internal model to predict with; an anticipating "
        "teacher needs one (anticipation_s = 0 judges the state seen)"]


def test_unreadable_file(tmp_path):
    with pytest.raises(ProtocolError, match="cannot read"):
        load(tmp_path / "missing.toml")


def test_table_3_1_fills_the_parameters():
    protocol = load(QUICK).protocol
    assert protocol.conditions[0].params.e == (0.5,) and protocol.conditions[0].params.beta == 0.35


def test_conditions_inherit_the_shared_teacher_and_may_override_it():
    text = QUICK.read_text().replace('params = { human_model = "none" }', 'teacher = { delay = "tamer-uniform" }')
    protocol = parse(text)
    assert protocol.conditions[0].teacher.delay == "none"
    assert protocol.conditions[1].teacher.delay == "tamer-uniform"
    assert protocol.conditions[1].teacher.feedback_probability == 0.5


@pytest.mark.parametrize("n", [2, 3, 4, 5])
def test_williams_design_is_balanced(n):
    rows = williams_rows(n)
    for position in range(n):  # every condition equally often in every position
        assert sorted(row[position] for row in rows) == sorted(list(range(n)) * (len(rows) // n))
    follows = {}
    for row in rows:  # every condition directly after every other equally often
        for a, b in zip(row, row[1:]):
            follows[a, b] = follows.get((a, b), 0) + 1
    assert len(follows) == n * (n - 1) and len(set(follows.values())) == 1


def test_participants_cycle_through_the_latin_square():
    protocol = load(QUICK).protocol
    orders = [condition_order(protocol, p) for p in range(6)]
    assert orders[0] == [0, 1, 2] and orders[0] != orders[1] and len({tuple(o) for o in orders}) == 6


def test_seeds_do_not_depend_on_the_number_of_participants():
    protocol = load(QUICK).protocol
    few = {j.spawn_key: j.generator().random() for j in build_plan(protocol, 2)}
    many = {j.spawn_key: j.generator().random() for j in build_plan(protocol, 5)}
    assert all(many[k] == v for k, v in few.items())
    assert len(set(many.values())) == len(many)


def test_feature_centres_must_fit_the_task():
    text = QUICK.read_text().replace("[[conditions]]", "[features]\ncentres = [[-1, 1], [-1, 1]]\n\n[[conditions]]", 1)
    with pytest.raises(ProtocolError, match="centres for 2 dimensions; cartpole observes 4"):
        parse(text)
    text = QUICK.read_text().replace("[[conditions]]", "[features]\ncentres = [[1, -1], [0, 1], [0, 1], [0, 1]]\n\n[[conditions]]", 1)
    with pytest.raises(ProtocolError, match="dimension 0 must increase"):
        parse(text)


def test_the_sequential_hybrid_needs_the_episodes_advised():
    message = problem('learner = "coach"', 'learner = "seq-coach-ps"')
    assert message == ("bad.toml: conditions[0]: seq-coach-ps needs advised_episodes, the episodes in which the "
                       "participant advises before policy search takes over (the thesis: 50)")


def test_only_an_advised_condition_has_advised_episodes():
    message = problem('learner = "coach"', 'learner = "cem"\nruns = 2\nadvised_episodes = 5')
    assert message == "bad.toml: conditions[0]: advised_episodes: no participant advises cem"


def test_a_runs_session_episodes_are_the_episodes_its_participant_acted_in_before_it():
    # example-quick: three conditions, each one teaching stage of 2 runs × 20 episodes, in the
    # participant's order; the fatigue of a simulated teacher counts them.
    protocol = load(QUICK).protocol
    jobs = [j for j in build_plan(protocol) if j.participant_index == 1]
    assert [j.session_episodes for j in jobs] == [0, 20, 40, 60, 80, 100]
    assert [j.condition_index for j in jobs] == [c for c in condition_order(protocol, 1) for _ in range(2)]
