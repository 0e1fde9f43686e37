"""The runner and the study file: repeatability, batch independence, crash safety, resume."""

import os
import signal
import sqlite3
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from records import committed, episode_table
from tqdm import tqdm

from study.interfaces import EpisodeRecord
from study.protocol.files import ProtocolError, ProtocolFile, parse
from study.protocol.plan import build_plan
from study.running import Batch, DivergedError, build_batch, simulate
from study.running.assembly import build_learner, build_participants
from study.running.simulate import run_batch
from study.store import Store, StoreError, check_study_file, set_aside
from tasks.cartpole import CartPole

QUICK = (Path(__file__).parents[1] / "protocols" / "example-quick.toml").read_text()


def small(episodes=6, participants=2, max_steps=300, **replace):
    text = (QUICK.replace("episodes = 20", f"episodes = {episodes}")
            .replace("simulated = 4", f"simulated = {participants}").replace("max_steps = 1000", f"max_steps = {max_steps}"))
    for old, new in replace.items():
        text = text.replace(old, new)
    return text


def run(text, out, **kwargs):
    path = simulate(ProtocolFile(text, "test.toml"), out, progress=False, **kwargs)
    store = Store.open(path)
    try:
        return store.episodes(), store
    finally:
        store.close()


def test_same_protocol_and_seed_give_identical_episode_tables(tmp_path):
    first, _ = run(small(), tmp_path / "a")
    second, _ = run(small(), tmp_path / "b")
    assert len(first) == 2 * 3 * 2 * 6
    assert first.equals(second)


def test_another_seed_gives_other_numbers(tmp_path):
    first, _ = run(small(), tmp_path / "a")
    other, _ = run(small().replace("seed = 2024", "seed = 2025"), tmp_path / "b")
    assert not first["episode_return"].equals(other["episode_return"])


def test_a_run_gives_the_same_numbers_alone_or_in_a_batch():
    protocol = parse(small())
    jobs = [j for j in build_plan(protocol) if j.condition == "coach"]

    def collect(batch_jobs):
        out = []
        build_batch(protocol, batch_jobs, list(range(len(batch_jobs)))).run(out.extend)
        return out

    together = collect(jobs)
    alone = collect(jobs[2:3])
    mine = [r for r in together if r.run_id == 2]
    assert [(r.episode, r.episode_return, r.corrections) for r in mine] == \
           [(r.episode, r.episode_return, r.corrections) for r in alone]
    np.testing.assert_array_equal(mine[-1].state["learner.w"], alone[-1].state["learner.w"])


def test_a_diverged_run_stops_with_a_clear_message_and_keeps_its_earlier_episodes(tmp_path):
    text = small(episodes=3)
    protocol = parse(text)
    jobs = [j for j in build_plan(protocol) if j.condition == "coach"][:1]
    kept = []

    class Exploding(CartPole):  # its rewards stop being numbers once an episode is recorded
        def reward(self, state, action, next_state):
            return super().reward(state, action, next_state) * (np.nan if kept else 1.0)

    task, condition = Exploding(max_steps=300), protocol.conditions[0]
    batch = Batch(task, build_learner(protocol, condition, task, 1), build_participants(protocol, condition, task, jobs),
                  "correction", [jobs[0].generator()], np.array([3]), [0])
    with pytest.raises(DivergedError, match="episode 2: the return is not a number"):
        batch.run(kept.extend)
    assert [r.episode for r in kept] == [0]


def test_every_episode_has_a_trace_and_a_snapshot(tmp_path):
    episodes, store = run(small(), tmp_path)
    store = Store.open(store.path)
    trace = store.trace(1, 0)
    length = episodes["length"].iloc[0]
    assert trace["obs"].shape == (length, 4) and trace["feedback"].shape == (length, 1)
    assert int((trace["feedback"] != 0).any(axis=1).sum()) == episodes["corrections"].iloc[0]
    assert store.db.execute("SELECT COUNT(*) FROM snapshots").fetchone()[0] == len(episodes)
    meta = store.meta()
    assert meta["study_seed"] == "2024" and len(meta["protocol_sha256"]) == 64 and meta["protocol_text"] == small()
    store.close()


def test_an_existing_study_file_is_never_overwritten(tmp_path):
    run(small(), tmp_path)
    with pytest.raises(StoreError, match="already exists"):
        run(small(), tmp_path)
    moved = set_aside(tmp_path / "example-quick.sqlite")
    assert moved.exists() and not (tmp_path / "example-quick.sqlite").exists()


def test_resume_refuses_a_changed_protocol(tmp_path):
    run(small(), tmp_path)
    with pytest.raises(StoreError, match="different protocol"):
        run(small(episodes=7), tmp_path, resume=True)


def test_resume_refuses_another_number_of_participants(tmp_path):
    run(small(), tmp_path)
    with pytest.raises(StoreError, match="participants"):
        run(small(), tmp_path, resume=True, participants=3)


def record(run_id, episode):
    return EpisodeRecord(run_id, episode, 1.0, 1, 0, True, None, 0, {"x": np.zeros(1)}, {"g": 1})


def test_a_full_disk_gets_a_clear_message_and_keeps_what_was_recorded(tmp_path):
    store = Store.create(tmp_path / "s.sqlite", {"participants": "1"})
    store.db.execute("INSERT INTO runs VALUES (1, 'sub-01', 'c', 0, 'teaching', 0, 0, 9, '[0]')")
    store.commit([record(1, 0)])
    pages = store.db.execute("PRAGMA page_count").fetchone()[0]
    store.db.execute(f"PRAGMA max_page_count = {pages}")  # the database cannot grow: as a full disk
    big = record(1, 1)
    big.state = {"x": np.random.default_rng(0).random(100_000)}
    with pytest.raises(StoreError, match="disk is full.*intact"):
        store.commit([big])
    assert store.episodes_done() == {1: 1}
    store.close()


class FailingCommit:
    """A connection whose next COMMIT fails, as it does when the disk fills while SQLite writes
    the transaction out."""

    def __init__(self, db):
        self.db, self.failed = db, False

    def execute(self, sql, *args):
        if sql == "COMMIT" and not self.failed:
            self.failed = True
            raise sqlite3.OperationalError("database or disk is full")
        return self.db.execute(sql, *args)

    def __getattr__(self, name):
        return getattr(self.db, name)


def test_a_failed_commit_is_rolled_back_with_a_clear_message_and_the_next_commit_works(tmp_path):
    store = Store.create(tmp_path / "s.sqlite", {"participants": "1"})
    store.db.execute("INSERT INTO runs VALUES (1, 'sub-01', 'c', 0, 'teaching', 0, 0, 9, '[0]')")
    store.db = FailingCommit(store.db)
    with pytest.raises(StoreError, match="disk is full, could not record the episode.*intact"):
        store.commit([record(1, 0)])
    assert not store.db.in_transaction and store.episodes_done() == {}
    store.commit([record(1, 0)])  # the next commit is not caught in a transaction left open
    assert store.episodes_done() == {1: 1}
    store.close()


def test_the_study_file_records_the_text_of_the_protocol_that_ran(tmp_path):
    text = small(episodes=1)
    _, store = run(text, tmp_path)
    store = Store.open(store.path)
    meta = store.meta()
    store.close()
    assert meta["protocol_text"] == text and parse(meta["protocol_text"]) == ProtocolFile(text).protocol
    with pytest.raises(ProtocolError):  # a protocol file is its text, validated: it cannot hold another protocol
        ProtocolFile(text.replace('learner = "coach"', 'learner = "choach"'))


def test_a_file_that_is_not_a_study_is_refused(tmp_path):
    path = tmp_path / "x.sqlite"
    path.write_text("not a database")
    with pytest.raises(StoreError, match="not a study file"):
        Store.open(path)


#: Small studies of each loop and task kind: the step loop on an array task, the step loop on an
#: engine task (pybullet), the roll-out loop of an episodic learner and of a hybrid, and a
#: demonstration stage before the step loop (pybullet).
PROTOCOLS = Path(__file__).parents[1] / "protocols"
KINDS = {
    "array-task": (small(episodes=25, participants=3, max_steps=1000), "example-quick"),
    "engine-task": ((PROTOCOLS / "example-arm.toml").read_text().replace("episodes = 15", "episodes = 10")
                    .replace("simulated = 2", "simulated = 1").replace('name = "planar-arm"',
                                                                     'name = "planar-arm"\nmax_steps = 60'),
                    "example-arm"),
    "episodic-learner": ((PROTOCOLS / "example-cem.toml").read_text().replace("runs = 5", "runs = 3")
                         .replace("episodes = 300", "episodes = 100")
                         .replace('name = "cartpole-centred"', 'name = "cartpole-centred"\nmax_steps = 400'),
                         "example-cem"),
    "hybrid-learner": ((PROTOCOLS / "ch4-fig4-5-hybrids-eta20.toml").read_text().replace("runs = 50", "runs = 2")
                       .replace("episodes = 500", "episodes = 20").replace("simulated = 20", "simulated = 2")
                       .replace("advised_episodes = 50", "advised_episodes = 5").replace("final_window = 50", "final_window = 5")
                       .replace("max_steps = 5000", "max_steps = 100"),
                       "ch4-fig4-5-hybrids-eta20"),
    "step-based-learner": ((PROTOCOLS / "ch5-fig5-13-viapoint-1dof.toml").read_text().replace("runs = 20", "runs = 3")
                           .replace("episodes = 500", "episodes = 300"), "ch5-fig5-13-viapoint-1dof"),
    "demonstrations": ((PROTOCOLS / "example-letters.toml").read_text().replace("simulated = 3", "simulated = 2")
                       .replace('symbol = "a"', 'symbol = "a"\nmax_steps = 40'), "example-letters"),
}


@pytest.mark.parametrize("kind", ["engine-task", "episodic-learner", "hybrid-learner", "step-based-learner",
                                  "demonstrations"])  # the array task's: above
def test_same_seed_gives_identical_records_on_an_engine_task_and_in_the_rollout_loop(kind, tmp_path):
    text, name = KINDS[kind]
    tables = [episode_table(simulate(ProtocolFile(text, "p.toml"), tmp_path / out, progress=False))
              for out in ("a", "b")]
    assert len(tables[0][0]) > 0
    assert tables[0] == tables[1]


@pytest.mark.parametrize("kind", KINDS)
def test_sigkill_then_resume_gives_the_records_of_an_uninterrupted_run(kind, tmp_path):
    text, name = KINDS[kind]
    protocol_file = tmp_path / "p.toml"
    protocol_file.write_text(text)
    command = [sys.executable, "-m", "study.cli", "simulate", str(protocol_file), "--no-progress"]
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parents[1])}
    killed = tmp_path / "killed"
    process = subprocess.Popen(command + ["--out", str(killed)], env=env)
    study = killed / f"{name}.sqlite"
    planned = sum(j.episodes for j in build_plan(parse(text)))
    deadline = time.monotonic() + 120
    while committed(study) < planned // 4 and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.05)
    process.send_signal(signal.SIGKILL)
    process.wait()
    partial, _ = episode_table(study)
    assert 0 < len(partial) < planned, "the kill must land in the middle of the run"
    subprocess.run(command + ["--out", str(killed), "--resume"], env=env, check=True)
    subprocess.run(command + ["--out", str(tmp_path / "whole")], env=env, check=True)
    resumed, whole = episode_table(study), episode_table(tmp_path / "whole" / f"{name}.sqlite")
    assert len(whole[0]) == planned
    assert resumed == whole
    assert set(partial) <= set(resumed[0])  # nothing committed before the kill was lost or changed


def test_a_batch_regrouped_as_its_runs_finish_gives_the_records_of_one_uninterrupted_batch(tmp_path):
    protocol = parse(small(participants=3))
    coach = [j for j in build_plan(protocol) if j.condition == "coach"]
    jobs = [replace(j, episodes=2 + 2 * i) for i, j in enumerate(coach)]  # 2 to 12 episodes
    whole = []
    build_batch(protocol, jobs, list(range(len(jobs)))).run(whole.extend)
    store = Store.create(tmp_path / "s.sqlite", {})
    ids = store.add_runs(jobs)
    batches = 0
    while todo := [j for j in jobs if store.episodes_done().get(ids[j.spawn_key], 0) < j.episodes]:
        run_batch(protocol, todo, ids, store.episodes_done(), store, tqdm(disable=True))
        batches += 1
    recorded = {(r, e): g for r, e, g in store.db.execute("SELECT run_id, episode, episode_return FROM episodes")}
    store.close()
    assert batches > 1  # it did regroup
    assert recorded == {(ids[jobs[r.run_id].spawn_key], r.episode): r.episode_return for r in whole}


def test_each_simulation_logs_its_wall_time_and_episodes_and_files_without_the_log_still_read(tmp_path):
    source = ProtocolFile(small(episodes=3, participants=1), "p.toml")
    path = simulate(source, tmp_path, progress=False)
    simulate(source, tmp_path, resume=True, progress=False)  # nothing left to do
    store = Store.open(path)
    log = store.simulations()
    planned = store.episodes_planned()
    store.close()
    assert log.episodes.tolist() == [planned, 0] and (log.seconds > 0).all()
    assert log.git_commit.nunique() == 1
    db = sqlite3.connect(path)
    db.execute("DROP TABLE simulations")  # as a file made before the log
    db.commit()
    db.close()
    check_study_file(path)
    store = Store.open(path)
    assert store.simulations().empty
    store.close()
