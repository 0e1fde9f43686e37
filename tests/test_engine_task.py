"""An engine task end to end: the planar arm in pybullet through the protocol, the step loop, a
live session and its replay, the report and the Gymnasium checker."""

import sqlite3
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium.utils.env_checker import check_env

import tasks.gym_adapter  # noqa: F401  (registers the environments)
from reports.build import build_report
from study.live.replay import replay_study
from study.live.scripted import ScriptedParticipant, tap
from study.live.session import SessionOptions, run_session
from study.protocol.files import ProtocolFile
from study.running import simulate
from study.store import Store

ARM = (Path(__file__).parents[1] / "protocols" / "example-arm.toml").read_text()


def short(episodes=2, max_steps=40, participants=1):
    return (ARM.replace("episodes = 15", f"episodes = {episodes}").replace("simulated = 2", f"simulated = {participants}")
            .replace('name = "planar-arm"', f'name = "planar-arm"\nmax_steps = {max_steps}'))


def test_the_arm_passes_gymnasiums_checker():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the checker's advice on unbounded velocity observations
        env = gym.make("coach_study/PlanarArm-v0").unwrapped
        check_env(env)
        env.close()


def test_a_simulated_study_on_the_arm_reaches_its_report(tmp_path):
    path = simulate(ProtocolFile(short(episodes=3), "arm.toml"), tmp_path, progress=False)
    store = Store.open(path)
    episodes = store.episodes()
    store.close()
    assert set(episodes["condition"]) == {"coach", "teleoperation"} and len(episodes) == 2 * 2 * 3
    assert (episodes["episode_return"] < 0).all()  # minus the tip's distance, summed
    page = build_report(path, tmp_path / "report").read_text()
    assert "planar-arm" in page and "<img" in page


def corrections(place):
    """More shoulder torque every 5 steps, less elbow torque every 7: the scripted teacher."""
    return (tap("left") if place.step % 5 == 1 else []) + (tap("d") if place.step % 7 == 2 else [])


def test_a_live_session_on_the_arm_replays_exactly(tmp_path):
    (tmp_path / "roster").mkdir()
    (tmp_path / "roster" / "participants.tsv").write_text("participant_id\tage\toccupation\tgroup\nsub-01\t30\tstudent\tA\n")
    protocol = tmp_path / "arm.toml"
    protocol.write_text(short())
    result = run_session(protocol, "sub-01", tmp_path / "out", tmp_path / "roster",
                         SessionOptions(driver=ScriptedParticipant(corrections), pace=False, log=lambda message: None))
    assert result.status == "finished"
    db = sqlite3.connect(result.path)
    presses = db.execute("SELECT COUNT(*) FROM events WHERE kind = 'down'").fetchone()[0]
    learned = db.execute("SELECT state FROM snapshots ORDER BY run_id, episode").fetchall()
    db.close()
    assert presses > 10 and len(learned) == 2 * 2 * 2  # COACH and teleoperation, 2 runs of 2 episodes
    replayed = replay_study(result.path, report=lambda line: None)
    assert len(replayed) == 8 and all(r.matches for r in replayed)
    assert len({r.replayed for r in replayed}) > 1 and np.isfinite([r.replayed for r in replayed]).all()
