"""Live sessions driven by a scripted participant through pygame's event queue (SDL's dummy
video driver): the records of a whole session, a crash and its resume, replay, the order of
conditions, refusals, and pauses."""

import os
import re
import shutil
import signal
import sqlite3
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from study.live.inputs import InputUnavailable
from study.live.replay import replay_study
from study.live.scripted import ScriptedParticipant, tap
from study.live.session import (
    SessionError,
    SessionOptions,
    live_path,
    roster_index,
    run_session,
    session_order,
)
from study.protocol.files import load
from study.protocol.plan import williams_rows
from study.roster import Roster, RosterError
from study.store import Store

ROOT = Path(__file__).parents[1]
ROSTER = "participant_id\tage\toccupation\tgroup\n" + "".join(f"sub-{i:02d}\t{20 + i}\tstudent\tA\n" for i in range(1, 7))
QUICK_STAGES = '''[[stages]]
kind = "instructions"
text = "# Teaching the cart-pole\\nCorrect the force whenever you think it should be larger or smaller."

[[stages]]
kind = "teaching"
runs = 2
episodes = 20
'''
STAGES = '''[[stages]]
kind = "instructions"
text = "# Teaching the cart-pole\\nCorrect the force whenever it should be larger or smaller."

[[stages]]
kind = "demo"
seconds = 0.2

[[stages]]
kind = "practice"
episodes = 1

[[stages]]
kind = "teaching"
episodes = 2

[[stages]]
kind = "break"
seconds = 30
text = "# Break\\nRest a moment."
'''
EPISODES = 3 * (1 + 2)  # conditions × (practice + teaching)


def small_protocol(folder: Path) -> Path:
    """example-quick with 60-step episodes and every kind of stage."""
    text = (ROOT / "protocols" / "example-quick.toml").read_text()
    assert QUICK_STAGES in text
    text = text.replace(QUICK_STAGES, STAGES).replace("max_steps = 1000", "max_steps = 60")
    path = folder / "p.toml"
    path.write_text(text)
    return path


def script(place):
    """The scripted participant's keys: RIGHT at steps 3, 10, 17 ..., LEFT at 5, 16, 27 ...; at
    step 38 both, which cancel."""
    keys = []
    if place.step % 7 == 3:
        keys += tap("right")
    if place.step % 11 == 5:
        keys += tap("left")
    return keys


def expected_signal(step):
    return (step % 7 == 3) - (step % 11 == 5)


@pytest.fixture
def study(tmp_path):
    (tmp_path / "roster").mkdir()
    (tmp_path / "roster" / "participants.tsv").write_text(ROSTER)
    return tmp_path, small_protocol(tmp_path)


def session(study, participant="sub-02", out="out", **options):
    folder, protocol = study
    options.setdefault("driver", ScriptedParticipant(script))
    options.setdefault("pace", False)
    return run_session(protocol, participant, folder / out, folder / "roster",
                       SessionOptions(log=lambda message: None, **options))


def tables(path):
    """Every record of a study file that must be reproduced exactly (not times or dates)."""
    db = sqlite3.connect(path)
    out = {name: db.execute(query).fetchall() for name, query in {
        "runs": "SELECT * FROM runs ORDER BY run_id",
        "episodes": "SELECT * FROM episodes ORDER BY run_id, episode",
        "traces": "SELECT * FROM traces ORDER BY run_id, episode",
        "snapshots": "SELECT * FROM snapshots ORDER BY run_id, episode",
        "events": "SELECT run_id, episode, step, device, name, kind FROM events ORDER BY rowid",
        "timing": "SELECT run_id, episode, period FROM timing ORDER BY run_id, episode",
    }.items()}
    db.close()
    return out


def test_a_whole_session_is_recorded_episode_by_episode_with_its_events_and_timing(study):
    result = session(study)
    assert result.status == "finished" and result.episodes == EPISODES
    protocol = load(study[1]).protocol
    store = Store.open(result.path)
    sessions = store.sessions()
    assert len(sessions) == 1
    row = sessions.iloc[0]
    assert (row.participant, row.participant_index, row.session, row.label, row.status) == ("sub-02", 1, 1, "sub-02", "finished")
    assert row.condition_order == '["' + '", "'.join(session_order(protocol, 1)) + '"]'
    assert row.ended is not None and row.paced == 0

    episodes = store.episodes()
    assert len(episodes) == EPISODES
    order = session_order(protocol, 1)
    assert [episodes[episodes.condition == c].position.iloc[0] for c in order] == [0, 1, 2]
    events = store.events()
    for run_id, episode in store.db.execute("SELECT run_id, episode FROM episodes").fetchall():
        length, corrections = store.db.execute("SELECT length, corrections FROM episodes WHERE run_id = ? "
                                               "AND episode = ?", (run_id, episode)).fetchone()
        mine = events[(events.run_id == run_id) & (events.episode == episode)]
        expected = [(t, name, kind) for t in range(length) for name in ("right", "left")
                    if (name == "right" and t % 7 == 3) or (name == "left" and t % 11 == 5) for kind in ("down", "up")]
        assert sorted(zip(mine.step, mine.name, mine.kind)) == sorted(expected)
        assert (mine.device == "keyboard").all() and mine.time.is_monotonic_increasing
        h = store.trace(run_id, episode)["feedback"][:, 0]
        assert h.tolist() == [expected_signal(t) for t in range(length)]
        assert corrections == sum(expected_signal(t) != 0 for t in range(length))
    timing = store.timing()
    assert len(timing) == EPISODES and np.allclose(timing.period, 0.02)
    store.close()


HANG = """
import os, sys, time
os.environ["SDL_VIDEODRIVER"] = "dummy"
sys.path.insert(0, {tests!r})
from study.live.scripted import ScriptedParticipant
from study.live.session import SessionOptions, run_session
from test_live_session import script


class Hanging(ScriptedParticipant):
    episodes = 0

    def __call__(self, place):
        if place.screen == "episode" and place.step == 0:
            Hanging.episodes += 1
        if place.screen == "episode" and Hanging.episodes == {hang_in} and place.step == 10:
            open({marker!r}, "w").close()
            time.sleep(600)
        super().__call__(place)


run_session({protocol!r}, "sub-02", {out!r}, {roster!r}, SessionOptions(pace=False, driver=Hanging(script)))
"""


def test_a_session_killed_mid_episode_resumes_with_the_learner_restored_and_the_same_records(study):
    folder, protocol = study
    marker = folder / "hanging"
    code = HANG.format(tests=str(Path(__file__).parent), hang_in=3, marker=str(marker), protocol=str(protocol),
                       out=str(folder / "killed"), roster=str(folder / "roster"))
    process = subprocess.Popen([sys.executable, "-c", code], env={**os.environ, "PYTHONPATH": str(ROOT)})
    deadline = time.monotonic() + 60
    while not marker.exists() and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.02)
    process.send_signal(signal.SIGKILL)
    process.wait()
    assert marker.exists(), "the session must reach the third episode"
    killed = folder / "killed" / "example-quick-live.sqlite"
    before = tables(killed)
    assert len(before["episodes"]) == 2  # the practice episode and the first teaching episode
    in_progress = before["episodes"][-1][0]  # the teaching run, one episode recorded
    store = Store.open(killed)
    assert store.sessions().status.tolist() == ["running"]
    saved, _ = store.last_snapshot(in_progress)
    store.close()

    with pytest.raises(SessionError, match="interrupted.*--resume"):
        session(study, out="killed")
    restored = {}

    class Watching(ScriptedParticipant):
        def __call__(self, place):
            if place.screen == "episode" and place.step == 0 and not restored:
                restored.update({f"learner.{k}": v for k, v in place.batch.learner.snapshot(0).items()})
            super().__call__(place)

    resumed = session(study, out="killed", resume=True, driver=Watching(script))
    assert resumed.status == "finished" and resumed.episodes == EPISODES - 2
    learner = {k: v for k, v in saved.items() if k.startswith("learner.")}
    assert restored.keys() == learner.keys() and all(np.array_equal(restored[k], learner[k]) for k in learner)

    session(study, out="whole")
    after, whole = tables(killed), tables(folder / "whole" / "example-quick-live.sqlite")
    assert after == whole
    for table in ("episodes", "traces", "snapshots"):
        assert set(before[table]) <= set(after[table])  # nothing recorded before the kill changed
    store = Store.open(killed)
    row = store.sessions().iloc[0]
    assert (row.status, row.resumed) == ("finished", 1)
    store.close()
    assert all(r.matches for r in replay_study(killed, report=lambda line: None))


def test_replaying_a_session_gives_exactly_its_returns_and_a_changed_event_shows(study, capsys):
    result = session(study)
    replayed = replay_study(result.path)
    assert len(replayed) == EPISODES and all(r.matches for r in replayed)
    assert "sub-02 coach" in capsys.readouterr().out
    tampered = result.path.with_name("tampered.sqlite")
    shutil.copy(result.path, tampered)
    db = sqlite3.connect(tampered)
    run_id, episode = db.execute("SELECT run_id, MAX(episode) FROM episodes GROUP BY run_id LIMIT 1").fetchone()
    # Every RIGHT of one episode: with a person's delay, a correction in the first 0.2 s of an
    # episode credits no step, so a single deleted event might change nothing.
    db.execute("DELETE FROM events WHERE run_id = ? AND episode = ? AND name = 'right'", (run_id, episode))
    db.commit()
    db.close()
    assert not all(r.matches for r in replay_study(tampered, report=lambda line: None))


def test_the_replay_command_reports_and_exits_by_the_result(study, capsys):
    from study.cli import main

    result = session(study)
    assert main(["replay", str(result.path), "--participant", "sub-02"]) == 0
    assert f"{EPISODES} episodes replayed: {EPISODES} the same, 0 different" in capsys.readouterr().out
    assert main(["replay", str(result.path), "--participant", "sub-05"]) == 1
    assert "no session of sub-05" in capsys.readouterr().err


def test_conditions_are_balanced_over_a_full_latin_square_of_roster_participants(study):
    protocol = load(study[1]).protocol
    roster = Roster.load(study[0] / "roster")
    rows = williams_rows(len(protocol.conditions))
    assert len(rows) == len(roster.ids()) == 6
    orders = [session_order(protocol, roster_index(roster, p)) for p in roster.ids()]
    for position in range(3):
        assert Counter(order[position] for order in orders) == {c.id: 2 for c in protocol.conditions}
    pairs = Counter((a, b) for order in orders for a, b in zip(order, order[1:]))
    assert set(pairs.values()) == {2}  # each condition precedes each other equally often (Williams)


def test_a_finished_participant_is_refused_unless_a_new_session_is_asked_for(study):
    session(study)
    with pytest.raises(SessionError, match="finished the protocol.*--new-session"):
        session(study)
    with pytest.raises(SessionError, match="nothing to resume"):
        session(study, resume=True)
    second = session(study, new_session=True)
    assert second.status == "finished" and second.label == "sub-02_ses-2"
    store = Store.open(second.path)
    sessions = store.sessions()
    assert sessions.label.tolist() == ["sub-02", "sub-02_ses-2"] and sessions.session.tolist() == [1, 2]
    episodes = store.episodes()
    assert Counter(episodes.participant) == {"sub-02": EPISODES, "sub-02_ses-2": EPISODES}
    again = episodes[episodes.participant == "sub-02_ses-2"]
    assert all(k.count(",") == 4 for k in again.spawn_key)  # the session is a fifth number of the key
    ids = store.run_ids()
    start_1 = store.trace(ids[(1, 0, 3, 0)], 0)["obs"][0]
    start_2 = store.trace(ids[(1, 0, 3, 0, 1)], 0)["obs"][0]
    assert not np.array_equal(start_1, start_2)  # a new session draws new numbers
    store.close()
    assert all(r.matches for r in replay_study(second.path, report=lambda line: None))


def test_an_unknown_participant_gets_a_clear_error(study, capsys):
    with pytest.raises(RosterError, match="sub-99 is not in .*participants.tsv"):
        session(study, participant="sub-99")
    from study.cli import main

    folder, protocol = study
    code = main(["session", str(protocol), "--participant", "sub-9", "--roster", str(folder / "roster"),
                 "--out", str(folder / "out"), "--no-pacing"])
    assert code == 1 and re.search(r"error: sub-9 is not in .*close matches", capsys.readouterr().err)
    assert not live_path(load(protocol).protocol, folder / "out").exists()


class VirtualTime:
    """A time line that moves only when slept on (plus a microsecond per reading)."""

    def __init__(self):
        self.t = 1000.0

    def now(self):
        self.t += 1e-6
        return self.t

    def sleep(self, seconds):
        self.t += seconds


def test_a_pause_does_not_count_as_lateness(study):
    clock = VirtualTime()
    paused_at = []

    def pausing(place):
        if place.stage == "practice" and place.step == 5:
            paused_at.append(clock.t)
            return tap("p")
        return script(place)

    driver = ScriptedParticipant(pausing, pause_frames=60)  # 60 frames at 30 fps: two seconds paused
    result = session(study, pace=True, realtime=False, timer=clock.now, sleep=clock.sleep, driver=driver)
    assert result.status == "finished"
    assert len(paused_at) == 3 and sum(p.screen == "pause" for p in driver.places) == 3 * 60
    store = Store.open(result.path)
    timing = store.timing()
    assert (timing.late_steps == 0).all() and (timing.max_late < 0.001).all()
    p = store.events()
    assert len(p[(p.name == "p") & (p.kind == "down") & (p.step == 5)]) == 3  # one pause per practice episode
    store.close()


def test_esc_asks_and_an_abort_keeps_every_completed_episode(study):
    answers = iter(["n", "y"])

    class Aborting(ScriptedParticipant):
        def __call__(self, place):
            if place.screen == "confirm-abort":
                from study.live.scripted import post_key

                for name, kind in tap(next(answers)):
                    post_key(name, kind)
                return
            super().__call__(place)

    def script_with_esc(place):
        if place.stage == "teaching" and place.episode == 1 and place.step in (4, 20):
            return tap("escape")
        return script(place)

    result = session(study, driver=Aborting(script_with_esc))
    assert result.status == "aborted" and result.episodes == 2
    store = Store.open(result.path)
    assert store.sessions().status.tolist() == ["aborted"]
    assert len(store.episodes()) == 2
    store.close()
    resumed = session(study, resume=True)
    assert resumed.status == "finished" and resumed.episodes == EPISODES - 2


class ScriptedRecogniser:
    """A recogniser that sees the gesture ``more:0`` at every 4th poll and ``less:0``, with too
    little confidence, at every 9th."""

    def __init__(self):
        self.polls = 0

    def poll(self, now):
        from study.participants.gesture import Gesture

        self.polls += 1
        found = [Gesture("more:0", 0.9, now)] if self.polls % 4 == 0 else []
        return found + ([Gesture("less:0", 0.2, now)] if self.polls % 9 == 0 else [])


def test_a_gesture_session_records_the_recognised_gestures_and_replays_them(study):
    folder, protocol = study
    text = protocol.read_text().replace('learner = "coach"\n', 'learner = "coach"\ninterface = "gesture"\n')
    protocol.write_text(text)
    with pytest.raises(InputUnavailable, match="--camera"):
        session(study)
    result = session(study, recogniser=ScriptedRecogniser(), out="gestures")
    assert result.status == "finished"
    store = Store.open(result.path)
    events = store.events()
    gestures = events[events.device == "gesture"]
    assert set(zip(gestures.name, gestures.kind)) == {("more:0", "gesture"), ("less:0", "rejected")}
    assert len(events[events.device == "keyboard"]) > 0  # the keys are recorded, and not applied
    run_id, episode = store.db.execute("SELECT run_id, episode FROM episodes LIMIT 1").fetchone()
    h = store.trace(run_id, episode)["feedback"][:, 0]
    mine = gestures[(gestures.run_id == run_id) & (gestures.episode == episode) & (gestures.kind == "gesture")]
    assert np.flatnonzero(h).tolist() == sorted(mine.step)
    store.close()
    assert all(r.matches for r in replay_study(result.path, report=lambda line: None))


def test_dimension_select_mode_through_a_whole_session(tmp_path):
    (tmp_path / "roster").mkdir()
    (tmp_path / "roster" / "participants.tsv").write_text(ROSTER)
    protocol = tmp_path / "d.toml"
    protocol.write_text('[study]\nname = "d3"\ntitle = "d"\nseed = 1\n\n[task]\nname = "dribbling-3d"\nmax_steps = 30\n\n'
                        '[[conditions]]\nid = "coach-3d"\nlabel = "COACH 3-D"\nlearner = "coach"\nkeys = "select-dimension"\n\n'
                        '[[stages]]\nkind = "teaching"\nepisodes = 1\n\n[participants]\nsimulated = 1\n')

    def choose_then_correct(place):
        return {2: tap("2"), 4: tap("up"), 6: tap("3") + tap("down"), 8: tap("down")}.get(place.step, [])

    result = session((tmp_path, protocol), driver=ScriptedParticipant(choose_then_correct))
    store = Store.open(result.path)
    run_id = store.db.execute("SELECT run_id FROM episodes").fetchone()[0]
    h = store.trace(run_id, 0)["feedback"]
    assert {t: h[t].tolist() for t in np.flatnonzero(h.any(axis=1))} == {4: [0, 1, 0], 6: [0, 0, -1], 8: [0, 0, -1]}
    store.close()
    assert all(r.matches for r in replay_study(result.path, report=lambda line: None))


def test_closing_the_window_aborts_and_keeps_the_completed_episodes(study):
    import pygame

    def close_in_third_episode(place):
        if place.stage == "teaching" and place.episode == 1 and place.step == 7:
            pygame.event.post(pygame.event.Event(pygame.QUIT))
        return script(place)

    result = session(study, driver=ScriptedParticipant(close_in_third_episode))
    assert (result.status, result.episodes) == ("aborted", 2)
    store = Store.open(result.path)
    assert store.sessions().status.tolist() == ["aborted"] and len(store.episodes()) == 2
    store.close()


LETTERS = (Path(__file__).parents[1] / "protocols" / "example-letters.toml").read_text().replace(
    'symbol = "a"', 'symbol = "a"\nmax_steps = 40').replace('kind = "demonstration"\nepisodes = 5',
                                                        'kind = "demonstration"\nepisodes = 2')
INSTRUCTIONS = '[[stages]]\nkind = "instructions"'
TWO_CONDITIONS = LETTERS.replace("episodes = 5\n\n[participants]", "episodes = 2\n\n[participants]").replace(
    INSTRUCTIONS, '[[conditions]]\nid = "coach-plain"\nlabel = "COACH without H"\nlearner = "coach"\n'
                  'params = { human_model = "none" }\n\n' + INSTRUCTIONS)


def letters_session(tmp_path, text):
    (tmp_path / "roster").mkdir()
    (tmp_path / "roster" / "participants.tsv").write_text(ROSTER)
    (tmp_path / "letters.toml").write_text(text)
    return run_session(tmp_path / "letters.toml", "sub-01", tmp_path / "out", tmp_path / "roster",
                       SessionOptions(log=lambda message: None, pace=False, driver=ScriptedParticipant(
                           lambda place: tap("up") if place.step % 8 == 0 else [])))


def test_a_participant_draws_the_demonstrations_then_corrects_the_letter_and_the_session_replays(tmp_path):
    result = letters_session(tmp_path, TWO_CONDITIONS)
    store = Store.open(result.path)
    episodes, events, ids = store.episodes(), store.events(), store.run_ids()
    demos = {key[1]: [store.trace(i, e)["action"] for e in range(2)] for key, i in ids.items() if key[2] == 1}
    store.close()
    assert result.status == "finished"
    assert (episodes.stage == "demonstration").sum() == 4 and (episodes.stage == "teaching").sum() == 4
    drawn = events[events.device == "mouse"]
    assert {"down", "move", "up"} <= set(drawn.kind) and (events.device == "window").sum() == 4
    assert all(np.array_equal(a, b) for a, b in zip(demos[0], demos[1]))  # drawn once, the same in both conditions
    assert episodes[episodes.stage == "teaching"].corrections.min() > 0  # then the keys corrected the letter
    assert all(r.matches for r in replay_study(result.path, report=lambda line: None))


def test_a_participant_watches_each_stroke_then_draws_once_more_and_the_session_replays(tmp_path):
    more = LETTERS.replace(INSTRUCTIONS, '[[conditions]]\nid = "demos"\nlabel = "More demonstrations"\n'
                                         'learner = "imitation"\nepisodes = 2\n\n' + INSTRUCTIONS)
    result = letters_session(tmp_path, more)
    store = Store.open(result.path)
    episodes, events, ids = store.episodes(), store.events(), store.run_ids()
    teaching = {key: i for key, i in ids.items() if key[2] == 2}
    run = teaching[next(key for key in teaching if key[1] == 0)]  # the demos condition's run
    drawn = [store.trace(run, e)["feedback"] for e in range(2)]
    strokes = [store.trace(run, e)["action"] for e in range(2)]
    store.close()
    assert result.status == "finished"
    assert ((episodes.stage == "teaching") & (episodes.condition == "demos")).sum() == 2
    windows = events[(events.device == "window")]
    assert len(windows) == 2 + 2 + 2  # the demonstration stage's two drawings per condition seen, and one per stroke
    assert not np.allclose(strokes[0], strokes[1])  # the second stroke fits one more drawing
    assert all(np.abs(d).max() > 0 for d in drawn)  # each stroke's drawing is recorded with it
    assert all(r.matches for r in replay_study(result.path, report=lambda line: None))


CUP = (Path(__file__).parents[1] / "protocols" / "ch5-fig5-19-ball-in-cup-demo.toml").read_text().replace(
    'name = "ball-in-cup"', 'name = "ball-in-cup"\nmax_steps = 40').replace("episodes = 100", "episodes = 2").replace("trace_stride = 0", "trace_stride = 1")


def test_a_participant_draws_the_cups_path_then_corrects_it_with_the_six_keys_and_the_session_replays(tmp_path):
    (tmp_path / "roster").mkdir()
    (tmp_path / "roster" / "participants.tsv").write_text(ROSTER)
    (tmp_path / "cup.toml").write_text(CUP)
    keys = ["right", "up", "w", "left", "down", "s"]
    result = run_session(tmp_path / "cup.toml", "sub-01", tmp_path / "out", tmp_path / "roster",
                         SessionOptions(log=lambda message: None, pace=False, driver=ScriptedParticipant(
                             lambda place: tap(keys[place.step // 4 % 6]) if place.step % 4 == 0 else [])))
    store = Store.open(result.path)
    episodes, ids = store.episodes(), store.run_ids()
    demonstration = store.trace(next(i for key, i in ids.items() if key[2] == 1), 0)["action"]
    feedback = np.concatenate([store.trace(i, e)["feedback"] for key, i in ids.items() if key[2] == 2 for e in range(2)])
    store.close()
    assert result.status == "finished"
    assert (episodes.stage == "demonstration").sum() == 2 and (episodes.stage == "teaching").sum() == 4
    assert np.abs(demonstration[:, 0]).max() > 0.05 and np.all(demonstration[:, 1] == 0)  # drawn in the side view
    assert {tuple(np.flatnonzero(row)) for row in feedback if row.any()} == {(0,), (1,), (2,)}  # every axis corrected
    assert all(r.matches for r in replay_study(result.path, report=lambda line: None))
