"""Protocol files as a hostile or unlucky user writes them: every one gets one line naming the file
(and the key, where there is one), a non-zero exit and no traceback, from ``study validate`` and
``study simulate``, in well under a second each; no study file is left behind."""

from pathlib import Path

import pytest

from study.cli import main

PROTOCOLS = Path(__file__).parents[1] / "protocols"
QUICK = (PROTOCOLS / "example-quick.toml").read_text()
BICYCLE = (PROTOCOLS / "ch3-fig3-11-bicycle.toml").read_text()
DRIBBLING = (PROTOCOLS / "ch3-fig3-8-dribbling-3d.toml").read_text()


def edit(text, old, new):
    assert old in text, old
    return text.replace(old, new, 1)


CLAIM = b'\n[[analysis.claims]]\ntext = "t"\nmetric = "criterion_episodes"\ncondition = "coach"\nthesis_value = 1\n'


def quick(old, new):
    return edit(QUICK, old, new).encode()


#: name -> (the file's bytes, a fragment the one line must hold).
CASES = {
    # encodings
    "utf-16": (QUICK.encode("utf-16"), "UTF-16 text; save the protocol as UTF-8"),
    "latin-1 byte": (QUICK.replace("Quick example", "Quick ex\xe9mple").encode("latin-1"), "line 6: not UTF-8 text (byte 0xe9)"),
    "binary": (bytes(range(256)) * 4, "a binary file, not a protocol"),
    "nul in text": (QUICK.encode().replace(b"seed", b"se\x00ed", 1), "a binary file"),
    "too large": (QUICK.encode() + b"#" * 1_000_001, "larger than a protocol file can be"),
    "toml syntax": (quick("[task]", "[task"), "TOML syntax error"),
    "duplicate key": (quick("seed = 2024", "seed = 2024\nseed = 2025"), "TOML syntax error"),
    "empty": (b"", "no tables; a protocol has at least [study]"),
    "only comments": (b"  \n# a comment\n\n   # another\n", "no tables"),
    # types
    "episodes as a string": (quick("episodes = 20", 'episodes = "10"'), "stages[1].episodes: expected a valid integer, got '10'"),
    "episodes as a float": (quick("episodes = 20", "episodes = 20.0"), "stages[1].episodes: expected a valid integer"),
    "episodes as 1e12": (quick("episodes = 20", "episodes = 1e12"), "stages[1].episodes: expected a valid integer"),
    "seed as true": (quick("seed = 2024", "seed = true"), "study.seed: expected a valid integer"),
    "negative seed": (quick("seed = 2024", "seed = -1"), "study.seed: expected greater than or equal to 0"),
    "seed beyond 64 bits": (quick("seed = 2024", f"seed = {2**70}"), "study.seed: expected less than or equal to"),
    "infinite speed": (quick("max_steps = 1000", "max_steps = 1000\nspeed = inf"), "task.speed: expected a finite number"),
    "nan speed": (quick("max_steps = 1000", "max_steps = 1000\nspeed = nan"), "task.speed: expected a finite number"),
    "speed as a word": (quick("max_steps = 1000", 'max_steps = 1000\nspeed = "fast"'), "task.speed: expected a valid number"),
    "probability as a string": (quick("feedback_probability = 0.5", 'feedback_probability = "0.5"'),
                                "participants.teacher.feedback_probability: expected a valid number"),
    "nan bias": (quick('params = { human_model = "none" }', 'params = { human_model = "none", bias = nan }'),
                 "conditions[1].params.bias: expected a finite number"),
    "switch as a number": (quick('params = { human_model = "none" }', 'params = { human_model = "none", per_state_step = 1 }'),
                           "conditions[1].params.per_state_step: expected a valid boolean"),
    "error magnitude as a word": (quick('params = { human_model = "none" }', 'params = { human_model = "none", e = ["a"] }'),
                                  "conditions[1].params.e[0]: expected a valid number"),
    "no error magnitude": (quick('params = { human_model = "none" }', 'params = { human_model = "none", e = [] }'),
                           "conditions[1].params.e: needs one value per action dimension"),
    "study name as a number": (quick('name = "example-quick"', "name = 5"), "study.name: expected a valid string"),
    # sizes
    "runs 10^12": (quick("runs = 2", "runs = 1000000000000"), "stages[1].runs: expected less than or equal to 1000"),
    "participants 10^9": (quick("simulated = 4", "simulated = 1000000000"), "participants.simulated: expected less than or equal to 1000"),
    "steps 10^12": (quick("max_steps = 1000", "max_steps = 1000000000000"), "task.max_steps: expected less than or equal to 100000"),
    "a 5,000-digit integer": (quick("seed = 2024", "seed = " + "9" * 5000), "line 7, key seed: a number of more than 4300 digits"),
    "a plan too large": (quick("runs = 2", "runs = 1000").replace(b"simulated = 4", b"simulated = 1000"),
                         "the plan has 3,000,000 runs; a study may plan at most 1,000,000"),
    "trace stride 10^9": (quick("trace_stride = 1", "trace_stride = 1000000000"), "record.trace_stride: expected less than or equal to"),
    "no snapshot kept": (quick("trace_stride = 1", "trace_stride = 1\nsnapshot_every = 0"),
                         "record.snapshot_every: expected greater than or equal to 1, got 0"),
    "snapshots every -3 episodes": (quick("trace_stride = 1", "trace_stride = 1\nsnapshot_every = -3"),
                                    "record.snapshot_every: expected greater than or equal to 1, got -3"),
    "too many claims": (QUICK.encode() + CLAIM * 201, "analysis.claims: List should have at most 200 items"),
    # nesting
    "arrays 5,000 deep": (quick("seed = 2024", "seed = 2024\nx = " + "[" * 5000 + "]" * 5000), "arrays nested too deeply"),
    # names
    "unknown task": (quick('name = "cartpole"', 'name = "cartpol"'), "task.name: expected one of"),
    "unknown learner": (quick('learner = "coach"', 'learner = "coah"'), "conditions[0].learner: expected one of"),
    "unknown parameter": (quick('params = { human_model = "none" }', 'params = { human_model = "none", lambda = 1 }'),
                          "conditions[1].params.lambda: unknown key"),
    "unknown stage kind": (quick('kind = "teaching"', 'kind = "teachng"'), "stages[1].kind: expected one of"),
    "unknown delay": (quick('delay = "none"', 'delay = "tamer"'), "participants.teacher.delay: unknown delay density 'tamer'; name one of"),
    "unknown interface": (quick('params = { human_model = "none" }', 'params = { human_model = "none" }\ninterface = "mouse"'),
                          "conditions[1].interface: expected one of"),
    "study name with spaces": (quick('name = "example-quick"', 'name = "example quick"'), "study.name: String should match pattern"),
    "study name with a newline": (quick('name = "example-quick"', 'name = "example-quick\\n"'), "study.name: String should match pattern"),
    "duplicate condition ids": (quick('id = "coach-no-h"', 'id = "coach"'), "conditions: condition ids must be unique"),
    # references
    "unknown analysis reference": (quick('reference = "coach"\nscale', 'reference = "sarsa"\nscale'),
                                   "analysis.reference: 'sarsa' is not a condition"),
    "unknown claim condition": (quick('condition = "coach-no-h"', 'condition = "coach-nope"'),
                                "analysis.claims[0].condition: 'coach-nope' is not a condition"),
    "unknown claim metric": (quick('metric = "criterion_ratio"', 'metric = "criterion_ration"'),
                             "analysis.claims[0]: metric 'criterion_ration' is not a claim metric"),
    "claim without its number": (quick("thesis_value = 1.2", ""), "analysis.claims[0]: a criterion_ratio claim needs thesis_value"),
    "evaluation before teaching": (quick('[[stages]]\nkind = "teaching"', '[[stages]]\nkind = "evaluation"\nepisodes = 3\n\n'
                                         '[[stages]]\nkind = "teaching"'), "evaluates the teaching stage before it, and there is none"),
    "evaluation without scenarios": (quick("[order]", '[[stages]]\nkind = "evaluation"\nepisodes = 3\n\n[order]'),
                                     "stages[2]: cartpole has no evaluation scenarios"),
    "a default the task lacks": (quick('name = "cartpole"', 'name = "cartpole-centred"').replace(
        b'learner = "coach"\ninstructions', b'learner = "tamer"\ninstructions', 1),
        "conditions[0].params.alpha: required key is missing; tamer needs alpha, and the task cartpole-centred has no default"),
    "a learner on another task": (edit(DRIBBLING, 'name = "dribbling-3d"', 'name = "cartpole"').encode(),
                                  "coach-hybrid runs on dribbling-3d only"),
    "an error magnitude per dimension too many": (quick('params = { human_model = "none" }', 'params = { human_model = "none", e = [0.5, 0.8] }'),
                                                  "conditions[1].params.e: 2 values for 1 action dimension"),
    "boxes the task lacks": (edit(BICYCLE, 'name = "bicycle"', 'name = "mountaincar"').encode(),
                             "sarsa-tabular needs the task's boxes, and mountaincar has none"),
}


@pytest.mark.parametrize("case", CASES)
def test_a_hostile_protocol_gets_one_line_and_a_failing_exit(case, tmp_path, capsys):
    raw, fragment = CASES[case]
    path = tmp_path / "bad.toml"
    path.write_bytes(raw)
    for command in (["validate", str(path)], ["simulate", str(path), "--out", str(tmp_path / "out"), "--no-progress"]):
        assert main(command) == 1
        captured = capsys.readouterr()
        lines = captured.err.strip().splitlines()
        assert len(lines) == 1, lines
        assert str(path) in lines[0] and fragment in lines[0], lines[0]
        assert "Traceback" not in captured.err + captured.out
    assert not (tmp_path / "out").exists()  # nothing was made


def test_at_least_thirty_ways_are_tried():
    assert len(CASES) >= 30


def test_a_utf8_byte_order_mark_is_read(tmp_path, capsys):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + QUICK.encode())
    assert main(["validate", str(path)]) == 0
    assert "valid" in capsys.readouterr().out


@pytest.mark.parametrize("make, fragment", [(lambda p: p.mkdir(), "is a folder, not a protocol file"),
                                            (lambda p: None, "cannot read the protocol")])
def test_a_folder_or_a_missing_file_is_one_line(make, fragment, tmp_path, capsys):
    path = tmp_path / "p.toml"
    make(path)
    assert main(["validate", str(path)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0] and str(path) in err[0]
