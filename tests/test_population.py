"""Populations of simulated teachers: the files, the draws seeded per participant, what a study
records of them, and every bad file as one line."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from records import episode_table

from reports.build import build_report
from study.cli import main
from study.participants.population import read_population, read_profile
from study.participants.teachers import TeacherModel
from study.participants.teleoperator import OperatorModel
from study.protocol.files import load
from study.protocol.plan import AUTONOMOUS, Job, participant_generator
from study.running.people import parameter_rows
from study.store import Store

PROTOCOLS = Path(__file__).parents[1] / "protocols"
EXAMPLE = PROTOCOLS / "example-population.toml"
POPULATION = (PROTOCOLS / "profiles" / "example" / "population.toml").read_text()
PROFILE = (PROTOCOLS / "profiles" / "example" / "sub-01.toml").read_text()


def draws(population, participants, seed=1):
    return [population.model(lambda name, p=p: participant_generator(seed, p, "teacher", name), {})
            for p in range(participants)]


def test_the_same_seed_draws_the_same_participants_and_participants_differ():
    population = read_population(POPULATION, "population.toml", "teacher")
    first, again, other = draws(population, 5), draws(population, 5), draws(population, 5, seed=2)
    assert first == again
    assert first != other
    assert len({m.feedback_probability for m in first}) == 5
    assert len({m.delay for m in first}) == 5
    assert all(m.feedback_decay == 0.95 and m.min_alternation_s == 0.15 for m in first)  # [fixed]
    assert all(m.delay.startswith("lognormal(median=") and m.delay.endswith("sigma=0.25)") for m in first)


def test_the_draws_follow_their_distributions():
    text = """
[parameters.feedback_probability]
distribution = "beta"
a = 8.0
b = 11.0
[parameters.delay_median_s]
distribution = "lognormal"
median = 0.38
sigma = 0.2
[parameters.delay_sigma]
distribution = "fixed"
value = 0.3
[parameters.anticipation_s]
distribution = "normal"
mean = 0.05
sd = 0.08
"""
    models = draws(read_population(text, "p.toml", "teacher"), 2000)
    epsilon = np.array([m.feedback_probability for m in models])
    assert epsilon.mean() == pytest.approx(8 / 19, abs=3 * 0.11 / np.sqrt(2000))  # the beta's sd is 0.11
    medians = np.array([float(m.delay.split("median=")[1].split(",")[0]) for m in models])
    assert np.median(medians) == pytest.approx(0.38, rel=0.03)
    assert np.log(medians).std() == pytest.approx(0.2, rel=0.05)
    anticipation = np.array([m.anticipation_s for m in models])
    assert anticipation.min() == 0.0  # clipped to the field's range, not redrawn
    assert (anticipation == 0).mean() == pytest.approx(0.27, abs=0.03)  # P(N(0.05, 0.08) < 0)


def test_a_participants_parameter_does_not_change_when_another_parameter_is_added():
    one = read_population('[parameters.feedback_probability]\ndistribution = "beta"\na = 2.0\nb = 2.0\n', "p", "teacher")
    two = read_population('[parameters.mistake_probability]\ndistribution = "beta"\na = 1.0\nb = 9.0\n'
                          '[parameters.feedback_probability]\ndistribution = "beta"\na = 2.0\nb = 2.0\n', "p", "teacher")
    assert [m.feedback_probability for m in draws(one, 4)] == [m.feedback_probability for m in draws(two, 4)]


def test_a_profile_is_everyones_model_and_the_protocols_fields_apply_over_it():
    profile = read_profile(PROFILE, "sub-01.toml", "teacher")
    model = profile.model(lambda name: None, {"min_alternation_s": 0.2})
    assert model == TeacherModel(feedback_probability=0.41, feedback_decay=0.955, mistake_probability=0.04,
                                 delay="lognormal(median=0.38, sigma=0.27)", min_interval_s=0.16, min_alternation_s=0.2)


def simulate(folder, *extra):
    return main(["simulate", str(folder / "example-population.toml"), "--out", str(folder / "out"), "--no-progress",
                 *extra])


@pytest.fixture
def example(tmp_path):
    """The example protocol and its files, copied where a test may change them."""
    shutil.copy(EXAMPLE, tmp_path)
    shutil.copytree(PROTOCOLS / "profiles" / "example", tmp_path / "profiles" / "example")
    text = EXAMPLE.read_text().replace("simulated = 6", "simulated = 3").replace("episodes = 20", "episodes = 3")
    (tmp_path / "example-population.toml").write_text(text)
    return tmp_path


def test_a_study_records_each_participants_parameters_and_refuses_to_resume_with_a_changed_file(example, capsys):
    assert simulate(example) == 0
    path = example / "out" / "example-population.sqlite"
    shutil.copytree(example / "profiles", example / "kept")
    shutil.rmtree(example / "profiles")
    store = Store.open(path)
    parameters = store.parameters()
    meta = store.meta()
    store.close()
    drawn = parameters[(parameters.condition == "coach") & (parameters.name == "feedback_probability")]
    assert list(drawn.participant) == ["sub-sim01", "sub-sim02", "sub-sim03"]
    assert drawn.value.nunique() == 3
    profiled = parameters[(parameters.condition == "coach-sub-01") & (parameters.name == "feedback_probability")]
    assert set(profiled.value) == {0.41}
    assert json.loads(meta["protocol_files"])["profiles/example/population.toml"] == POPULATION
    page = build_report(path).read_text()  # from the study file alone: the population file is gone
    section = page[page.index("own parameters"):page.index("Stages per condition")]
    assert "each participant&#39;s own, from profiles/example/population.toml (below)" in page  # not the defaults
    for participant, epsilon in zip(drawn.participant, drawn.value):
        assert participant in section and f"{epsilon:.3g}" in section
    assert "feedback_probability = 0.41" in section  # the profile's, shared by all
    assert (path.parent / "example-population-report" / "figures" / "participant-parameters.svg").exists()
    shutil.move(example / "kept", example / "profiles")
    assert simulate(example, "--resume") == 0  # the same files: nothing to do
    population = example / "profiles" / "example" / "population.toml"
    population.write_text(population.read_text().replace("a = 8.0", "a = 9.0"))
    capsys.readouterr()
    assert simulate(example, "--resume") == 1
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "another text of profiles/example/population.toml" in lines[0], lines


def test_the_same_participant_has_the_same_parameters_in_every_condition_naming_the_file(example):
    text = (example / "example-population.toml").read_text().replace(
        'teacher = { profile = "profiles/example/sub-01.toml" }', "")
    (example / "example-population.toml").write_text(text)
    assert simulate(example) == 0
    store = Store.open(example / "out" / "example-population.sqlite")
    parameters = store.parameters()
    store.close()
    table = parameters.pivot_table(index=["participant", "name"], columns="condition", values="text", aggfunc="first")
    assert (table["coach"] == table["coach-sub-01"]).all()


def test_the_learners_credit_is_a_persons_for_a_drawn_teacher_unless_the_params_name_one(example):
    protocol = load(example / "example-population.toml").protocol
    assert [c.credit_delay() for c in protocol.conditions] == ["tamer-uniform", "tamer-uniform"]
    text = (example / "example-population.toml").read_text().replace(
        'params = { per_state_step = true }', 'params = { per_state_step = true, credit = "tamer-gamma" }', 1)
    (example / "example-population.toml").write_text(text)
    assert load(example / "example-population.toml").protocol.conditions[0].credit_delay() == "tamer-gamma"


def bad_population(example, text):
    (example / "profiles" / "example" / "population.toml").write_text(text)


#: name -> (the population file's text, or how to break the protocol, and a fragment of the one line).
CASES = {
    "missing": (None, "cannot read it"),
    "toml syntax": ("[parameters.feedback_probability\n", "TOML syntax error"),
    "a protocol instead": (EXAMPLE.read_text(), "not a population file (it has [study]"),
    "empty": ("", "not a population file (it is empty)"),
    "unknown field": ("[fixed]\nfeedback_probabilty = 0.5\n", "fixed.feedback_probabilty: not a field of the teacher "
                      "model (did you mean 'feedback_probability'?)"),
    "unknown parameter": ('[parameters.tiredness]\ndistribution = "beta"\na = 1.0\nb = 1.0\n',
                          "parameters.tiredness: not a numeric field of the teacher model"),
    "unknown distribution": ('[parameters.feedback_probability]\ndistribution = "gauss"\nmean = 0.5\nsd = 0.1\n',
                             "parameters.feedback_probability.distribution: expected one of 'beta'"),
    "wrong parameters": ('[parameters.feedback_probability]\ndistribution = "beta"\nmean = 0.5\n',
                         "parameters.feedback_probability: beta takes a, b, got mean"),
    "negative sd": ('[parameters.min_interval_s]\ndistribution = "normal"\nmean = 0.1\nsd = -1.0\n',
                    "sd must not be negative"),
    "parameter as a word": ('[parameters.feedback_probability]\ndistribution = "beta"\na = "8"\nb = 1.0\n',
                            "parameters.feedback_probability.a: expected a finite number"),
    "bad fixed value": ("[fixed]\nfeedback_probability = 1.5\n", "fixed.feedback_probability: input should be less "
                        "than or equal to 1"),
    "bad delay": ('[fixed]\ndelay = "lognormal(median=0.4)"\n', "fixed.delay"),
    "a protocol's field": ('[fixed]\npolicy = "cem"\n', "fixed.policy: the protocol sets policy"),
    "sigma without a median": ('[parameters.delay_sigma]\ndistribution = "fixed"\nvalue = 0.2\n',
                               "delay_median_s is missing"),
    "binary": ("\x00\x01", "a binary file, not a population"),
}


@pytest.mark.parametrize("case", CASES)
def test_a_bad_population_file_gets_one_line_and_a_failing_exit(case, example, capsys):
    text, fragment = CASES[case]
    population = example / "profiles" / "example" / "population.toml"
    if text is None:
        population.unlink()
    else:
        bad_population(example, text)
    path = example / "example-population.toml"
    for command in (["validate", str(path)], ["simulate", str(path), "--out", str(example / "out"), "--no-progress"]):
        assert main(command) == 1
        captured = capsys.readouterr()
        lines = captured.err.strip().splitlines()
        assert len(lines) == 1, lines
        assert str(path) in lines[0] and "participants.teacher.population" in lines[0], lines[0]
        assert fragment in lines[0], lines[0]
        assert "Traceback" not in captured.err + captured.out
    assert not (example / "out").exists()


def test_a_bad_profile_and_two_sources_get_one_line(example, capsys):
    profile = example / "profiles" / "example" / "sub-01.toml"
    path = example / "example-population.toml"
    for text, fragment in (("[fixed]\nfeedback_probability = 0.5\n", "not a profile file (it has [fixed])"),
                           (PROFILE.replace("[0.35, 0.47]", "[0.47, 0.35]"), "intervals.feedback_probability: expected [low, high]"),
                           ("[intervals]\nx = [1, 2]\n", "no [teacher] table")):
        profile.write_text(text)
        assert main(["validate", str(path)]) == 1
        lines = capsys.readouterr().err.strip().splitlines()
        assert len(lines) == 1 and "conditions[1].teacher.profile" in lines[0] and fragment in lines[0], lines
    profile.write_text(PROFILE)
    path.write_text(path.read_text().replace('{ profile = "profiles/example/sub-01.toml" }',
                                             '{ profile = "profiles/example/sub-01.toml", population = "x.toml" }'))
    assert main(["validate", str(path)]) == 1
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "name a population or a profile, not both" in lines[0], lines


def test_a_population_that_anticipates_needs_a_task_with_an_internal_model(example, capsys):
    bad_population(example, '[fixed]\nanticipation_s = 0.2\n')
    path = example / "example-population.toml"
    path.write_text(path.read_text().replace('name = "mountaincar"', 'name = "bicycle"'))
    assert main(["validate", str(path)]) == 1
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "anticipation_s: bicycle has no internal model" in lines[0], lines


OPERATORS = """
[study]
name = "operators"
title = "Teleoperators drawn from a population"
seed = 5

[task]
name = "mountaincar"
max_steps = 200

[[conditions]]
id = "teleoperation"
label = "Teleoperation"
learner = "teleoperation"

[[conditions]]
id = "teleoperation-profile"
label = "Teleoperation, one person"
learner = "teleoperation"
operator = { profile = "operator.toml" }

[[stages]]
kind = "teaching"
episodes = 2

[participants]
simulated = 3

[participants.operator]
population = "operators.toml"
deadband = 0.4
"""


def test_teleoperators_draw_from_a_population_and_a_profile_gives_an_operator(tmp_path):
    (tmp_path / "operators.toml").write_text('[fixed]\ndelay = "tamer-uniform"\n[parameters.slip_probability]\n'
                                             'distribution = "beta"\na = 2.0\nb = 30.0\n')
    (tmp_path / "operator.toml").write_text('[operator]\nperception_noise = 0.5\n[fit]\nparticipant = "sub-02"\n')
    path = tmp_path / "operators-study.toml"
    path.write_text(OPERATORS)
    assert main(["simulate", str(path), "--out", str(tmp_path / "out"), "--no-progress"]) == 0
    store = Store.open(tmp_path / "out" / "operators.sqlite")
    parameters, episodes = store.parameters(), store.episodes()
    store.close()
    slips = parameters[(parameters.condition == "teleoperation") & (parameters.name == "slip_probability")]
    assert slips.value.nunique() == 3 and set(parameters.role) == {"operator"}
    assert set(parameters[parameters.name == "deadband"].value) == {0.4}  # the protocol's, over both files
    noise = parameters[(parameters.condition == "teleoperation-profile") & (parameters.name == "perception_noise")]
    assert set(noise.value) == {0.5}
    assert len(episodes) == 2 * 3 * 2


def test_a_profile_equal_to_the_shared_teacher_gives_exactly_the_shared_teachers_records(tmp_path):
    # Every run with its own model, all of them the protocol's: the per-run path must give the
    # records of the shared one, bit for bit (the credit named, as the shared teacher's delay).
    shared = (PROTOCOLS / "example-delayed-teacher.toml").read_text()
    teacher = shared[shared.index("[participants.teacher]"):shared.index("[record]")]
    (tmp_path / "same.toml").write_text(teacher.replace("[participants.teacher]", "[teacher]"))
    profiled = shared.replace(teacher, '[participants.teacher]\nprofile = "same.toml"\n\n').replace(
        "params = { per_state_step = true }", 'params = { per_state_step = true, credit = "tamer-uniform" }')
    for name, text in (("shared.toml", shared), ("profiled.toml", profiled)):
        (tmp_path / name).write_text(text)
        assert main(["simulate", str(tmp_path / name), "--out", str(tmp_path / name[:-5]), "--scale", "quick",
                     "--no-progress"]) == 0
    files = [tmp_path / folder / "example-delayed-teacher-quick.sqlite" for folder in ("shared", "profiled")]
    assert episode_table(files[0]) == episode_table(files[1])
    assert len(episode_table(files[0])[0]) > 0



def test_the_first_participants_parameters_keep_their_label_beside_an_autonomous_condition():
    # Autonomous runs come last in the plan, with participant index 0: the first participant's.
    jobs = [Job("sub-sim01", 0, "teleoperation", 0, 0, "teaching", 0, 0, 5, 1),
            Job(AUTONOMOUS, 0, "sarsa", 1, 0, "teaching", 0, 0, 5, 1)]
    rows = parameter_rows({(0, "teleoperation", "operator"): OperatorModel(model_error=0.5)}, jobs)
    assert {row[0] for row in rows} == {"sub-sim01"}
    assert ("sub-sim01", "teleoperation", "operator", "model_error", 0.5, "0.5") in rows
