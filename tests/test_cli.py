"""The command line: what the experimenter sees."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from study.cli import after_interrupt, build_parser, main
from study.cli.reproduce import run_reproduce
from study.protocol.files import ProtocolFile
from study.running import simulate

PROTOCOLS = Path(__file__).parents[1] / "protocols"


def test_validate_summarises_a_valid_protocol(capsys):
    assert main(["validate", str(PROTOCOLS / "ch3-ablation-cartpole.toml")]) == 0
    out = capsys.readouterr().out
    assert "valid" in out and "coach-no-h" in out and "80 runs, 4,800 episodes planned" in out and "largest batch" in out


def test_validate_reports_a_bad_protocol_and_fails(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text((PROTOCOLS / "example-quick.toml").read_text().replace('name = "cartpole"', 'name = "pendulum"'))
    assert main(["validate", str(bad)]) == 1
    assert f"{bad}: task.name: expected one of" in capsys.readouterr().err


def test_simulate_refuses_to_overwrite_and_says_what_to_do(tmp_path, capsys):
    protocol = tmp_path / "p.toml"
    protocol.write_text((PROTOCOLS / "example-quick.toml").read_text().replace("episodes = 20", "episodes = 1")
                        .replace("simulated = 4", "simulated = 1"))
    args = ["simulate", str(protocol), "--out", str(tmp_path), "--no-progress"]
    assert main(args) == 0
    assert main(args) == 1
    assert "already exists; resume it with --resume" in capsys.readouterr().err
    assert main(args + ["--overwrite"]) == 0
    assert "moved the existing study file to" in capsys.readouterr().out
    assert len(list(tmp_path.glob("example-quick.sqlite.replaced-*"))) == 1


def test_report_of_a_missing_study_file(capsys):
    assert main(["report", "no/such.sqlite"]) == 1
    assert "no such study file" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["validate", "simulate", "report", "demo", "power", "reproduce", "chapter3", "chapter4",
                                     "chapter5"])
def test_every_command_has_help_with_an_example(command, capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args([command, "--help"])
    out = capsys.readouterr().out
    assert "usage: study" in out and ("example" in out or command == "demo")


def test_reproduce_covers_chapters_3_4_and_5(capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["reproduce", "--help"])
    out = capsys.readouterr().out
    assert "(now: 3, 4, 5)" in out and "--chapter 4 --scale quick" in out


def test_a_chapter_command_is_reproduce_for_that_chapter_into_its_own_folder():
    args = build_parser().parse_args(["chapter4", "--scale", "quick"])
    assert (args.command, args.chapter, args.out, args.scale) == (run_reproduce, [4], Path("chapter4"), "quick")
    assert build_parser().parse_args(["reproduce"]).chapter is None  # every chapter


@pytest.mark.parametrize("given, message", [("0", "expected 1 to 1,000, got 0"), ("5000", "expected 1 to 1,000, got 5000"),
                                            ("2.5", "expected a whole number, got '2.5'")])
def test_participants_must_be_a_whole_number_within_the_limit(given, message, capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["simulate", "p.toml", "--participants", given])
    assert message in capsys.readouterr().err


def study_file(tmp_path):
    text = (PROTOCOLS / "example-quick.toml").read_text().replace("episodes = 20", "episodes = 1").replace(
        "simulated = 4", "simulated = 1").replace("max_steps = 1000", "max_steps = 50")
    return simulate(ProtocolFile(text), tmp_path, progress=False)


def test_a_report_into_a_file_is_one_line(tmp_path, capsys):
    path, out = study_file(tmp_path), tmp_path / "taken"
    out.write_text("mine")
    assert main(["report", str(path), "--out", str(out)]) == 1
    assert capsys.readouterr().err.strip() == f"error: {out} is a file, not a folder for the report; choose another --out"
    assert out.read_text() == "mine"


def test_replaying_a_study_without_live_sessions_says_there_is_nothing_to_replay(tmp_path, capsys):
    path = study_file(tmp_path)
    assert main(["replay", str(path)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"error: {path} holds no live session (a study of simulated participants, or no session recorded "
                   "yet): there is nothing to replay"]


@pytest.mark.parametrize("argv, hint", [
    (["simulate", "p.toml", "--out", "my dir"], "continue with: study simulate p.toml --out 'my dir' --resume"),
    (["simulate", "p.toml", "--overwrite", "--scale", "quick"], "continue with: study simulate p.toml --scale quick --resume"),
    (["session", "p.toml", "--participant", "sub-01", "--out", "o"], "continue with: study session p.toml --participant sub-01 --out o --resume"),
    (["reproduce", "--scale", "quick", "--out", "c"], "the same command continues: study reproduce --scale quick --out c"),
    (["chapter4", "--scale", "quick"], "the same command continues: study chapter4 --scale quick"),
    (["report", "s.sqlite"], "nothing was left half-written"),
])
def test_after_an_interrupt_the_command_that_continues_is_given_whole(argv, hint):
    assert hint in after_interrupt(argv)


def test_no_banner_precedes_a_commands_output(tmp_path):
    path = study_file(tmp_path)
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parents[1])}
    env.pop("PYGAME_HIDE_SUPPORT_PROMPT", None)
    result = subprocess.run([sys.executable, "-m", "study.cli", "replay", str(path)], env=env, capture_output=True, text=True)
    assert result.returncode == 1 and "pygame" not in result.stdout + result.stderr
    assert result.stderr.startswith("error: ")
