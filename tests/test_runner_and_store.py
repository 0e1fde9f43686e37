"""The runner and the study file: repeatability, batch independence, crash safety, resume."""

import io
import json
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
from records import committed, episode_table, evaluated, every_table
from tqdm import tqdm

from study.interfaces import EpisodeRecord
from study.protocol.files import ProtocolError, ProtocolFile, parse
from study.protocol.plan import build_plan
from study.running import Batch, DivergedError, build_batch, simulate
from study.running.assembly import build_learner, build_participants
from study.running.simulate import run_batch, run_group, starts, writer
from study.store import Store, StoreError, check_study_file, pack, set_aside, unpack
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


def test_every_episode_has_a_trace_and_every_nth_and_the_last_a_snapshot(tmp_path):
    text = small(**{"trace_stride = 1": "trace_stride = 1\nsnapshot_every = 4"})  # 6 episodes a run
    episodes, store = run(text, tmp_path)
    store = Store.open(store.path)
    trace = store.trace(1, 0)
    length = episodes["length"].iloc[0]
    assert trace["obs"].shape == (length, 4) and trace["feedback"].shape == (length, 1)
    assert int((trace["feedback"] != 0).any(axis=1).sum()) == episodes["corrections"].iloc[0]
    assert store.db.execute("SELECT COUNT(*) FROM traces").fetchone()[0] == len(episodes)
    kept = store.db.execute("SELECT run_id, episode FROM snapshots ORDER BY run_id, episode").fetchall()
    assert kept == [(run, episode) for run in range(1, len(episodes) // 6 + 1) for episode in (3, 5)]
    meta = store.meta()
    assert meta["study_seed"] == "2024" and len(meta["protocol_sha256"]) == 64 and meta["protocol_text"] == text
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


@pytest.mark.parametrize("handed_on", [True, False])
def test_a_batch_regrouped_as_its_runs_finish_gives_the_records_of_one_uninterrupted_batch(handed_on, tmp_path):
    """The runs a stopped batch leaves start the next from their last episode's state, handed on
    in memory; without it they start from their last kept snapshot and simulate again what
    came after it, which gives the same records."""
    protocol = parse(small(participants=3, **{"trace_stride = 1": "trace_stride = 1\nsnapshot_every = 3"}))
    coach = [j for j in build_plan(protocol) if j.condition == "coach"]
    jobs = [replace(j, episodes=2 + 2 * i) for i, j in enumerate(coach)]  # 2 to 12 episodes
    whole = []
    build_batch(protocol, jobs, list(range(len(jobs)))).run(whole.extend)
    store = Store.create(tmp_path / "s.sqlite", {})
    ids = store.add_runs(jobs)
    checked, check = [], store.check_recorded
    store.check_recorded = lambda records: (checked.extend(records), check(records))
    batches, bar = [], tqdm(disable=True)
    if handed_on:
        run_group(protocol, jobs, [ids[j.spawn_key] for j in jobs], starts(jobs, store, ids, {}),
                  writer(store, {}, bar), on_batch=batches.append)
    while todo := [j for j in jobs if store.episodes_done().get(ids[j.spawn_key], 0) < j.episodes]:
        done = store.episodes_done()
        run_batch(protocol, todo, [ids[j.spawn_key] for j in todo], starts(todo, store, ids, done),
                  writer(store, done, bar))
        batches.append(todo)
    recorded = {(r, e): g for r, e, g in store.db.execute("SELECT run_id, episode, episode_return FROM episodes")}
    store.close()
    assert len(batches) > 1  # it did regroup
    assert recorded == {(ids[jobs[r.run_id].spawn_key], r.episode): r.episode_return for r in whole}
    assert (len(checked) == 0) == handed_on  # handed on, nothing is simulated twice


def snapshots(path):
    """A study file's snapshots, decoded, by run and episode."""
    store = Store.open(path)
    try:
        return {(r, e): (unpack(s), json.loads(g)) for r, e, s, g in store.db.execute("SELECT * FROM snapshots")}
    finally:
        store.close()


@pytest.mark.parametrize("kind", ["regrouped batches", "evaluation runs"])
def test_keeping_every_tenth_snapshot_changes_no_record_and_keeps_the_same_snapshots(kind, tmp_path):
    if kind == "regrouped batches":  # 23 episodes a run
        every, tenth = small(episodes=23, participants=1, **{"trace_stride = 1": "trace_stride = 1\nsnapshot_every = 1"}), \
            small(episodes=23, participants=1)
    else:  # 12 episodes a teaching run, 7 an evaluation run
        every, tenth = evaluated(12, "snapshot_every = 1"), evaluated(12)
    assert parse(tenth).record.snapshot_every == 10  # the default
    paths = [simulate(ProtocolFile(text, "p.toml"), tmp_path / out, progress=False)
             for text, out in ((every, "every"), (tenth, "tenth"))]
    tables = [every_table(path) for path in paths]
    for table in ("runs", "episodes", "traces", "events", "metrics"):
        assert tables[0][table] == tables[1][table], table
    assert len(tables[0]["episodes"]) > 0 and (kind == "regrouped batches" or len(tables[0]["metrics"]) > 0)
    planned = {row[0]: row[7] for row in tables[0]["runs"]}  # run id: episodes planned
    all_of_them, kept = snapshots(paths[0]), snapshots(paths[1])
    assert set(all_of_them) == {(r, e) for r, n in planned.items() for e in range(n)}
    assert set(kept) == {(r, e) for r, n in planned.items() for e in range(n) if (e + 1) % 10 == 0 or e == n - 1}
    for key, (state, generator) in kept.items():
        assert generator == all_of_them[key][1]
        assert state.keys() == all_of_them[key][0].keys()
        assert all(np.array_equal(v, all_of_them[key][0][k]) and v.dtype == all_of_them[key][0][k].dtype
                   for k, v in state.items())


def old_codec(path):
    """Rewrite every trace and snapshot of a study file as ``np.savez_compressed`` wrote them,
    the study files' codec before."""
    db = sqlite3.connect(path)
    for table, column in (("traces", "data"), ("snapshots", "state")):
        for rowid, blob in db.execute(f"SELECT rowid, {column} FROM {table}").fetchall():
            buffer = io.BytesIO()
            np.savez_compressed(buffer, **unpack(blob))
            db.execute(f"UPDATE {table} SET {column} = ? WHERE rowid = ?", (buffer.getvalue(), rowid))
    db.commit()
    db.close()


def test_blobs_of_the_old_codec_still_unpack():
    arrays = {"w": np.random.default_rng(3).random((9, 40)), "streak": np.array([2]), "selected": np.array(1),
              "flags": np.array([True, False]), "empty": np.zeros((0, 3), np.float32), "label": np.array(["ab", "c"])}
    for given in (arrays, {}):  # a teleoperation run's snapshot has no arrays (an npz of 22 bytes)
        buffer = io.BytesIO()
        np.savez_compressed(buffer, **given)
        for blob in (buffer.getvalue(), pack(given)):
            back = unpack(blob)
            assert back.keys() == given.keys()
            assert all(np.array_equal(back[k], v) and back[k].dtype == v.dtype and back[k].shape == v.shape
                       for k, v in given.items())
    with pytest.raises(StoreError, match="unknown format"):
        unpack(b"not an array")


def test_a_study_file_of_the_old_codec_is_read_and_resumed(tmp_path):
    """A file made before: every snapshot kept, every blob an npz; killed after its runs' fourth
    episode. It is read, and resumed to the records of a study made now."""
    text = small(episodes=6, participants=1, **{"trace_stride = 1": "trace_stride = 1\nsnapshot_every = 1"})
    whole = simulate(ProtocolFile(text, "p.toml"), tmp_path / "whole", progress=False)
    old = simulate(ProtocolFile(text, "p.toml"), tmp_path / "old", progress=False)
    old_codec(old)
    db = sqlite3.connect(old)
    for table in ("episodes", "traces", "snapshots"):
        db.execute(f"DELETE FROM {table} WHERE episode >= 4")
    db.commit()
    db.close()
    store = Store.open(old)
    assert store.trace(1, 0)["obs"].shape[1] == 4 and "learner.w" in store.last_snapshot(1)[0]
    store.close()
    simulate(ProtocolFile(text, "p.toml"), tmp_path / "old", resume=True, progress=False)
    resumed, made_now = every_table(old), every_table(whole)
    for table in ("runs", "episodes", "events", "metrics"):
        assert resumed[table] == made_now[table], table
    assert snapshots(old).keys() == snapshots(whole).keys()
    for (r, e), (state, generator) in snapshots(old).items():
        assert generator == snapshots(whole)[(r, e)][1]
        assert all(np.array_equal(v, snapshots(whole)[(r, e)][0][k]) for k, v in state.items())
    store, now = Store.open(old), Store.open(whole)
    for r, e, *_ in resumed["traces"]:
        assert all(np.array_equal(v, now.trace(r, e)[k]) for k, v in store.trace(r, e).items())
    store.close()
    now.close()


def test_an_episode_that_resumes_otherwise_than_recorded_is_refused_and_nothing_is_written(tmp_path):
    text = small(episodes=6, participants=1, **{"trace_stride = 1": "trace_stride = 1\nsnapshot_every = 3"})
    path = simulate(ProtocolFile(text, "p.toml"), tmp_path, progress=False)  # snapshots at episodes 3 and 6
    db = sqlite3.connect(path)
    for table in ("episodes", "traces", "snapshots"):  # run 1 killed in its sixth episode
        db.execute(f"DELETE FROM {table} WHERE run_id = 1 AND episode = 5")
    db.execute("UPDATE episodes SET episode_return = episode_return + 1 WHERE run_id = 1 AND episode = 4")
    db.commit()
    db.close()
    before = every_table(path)
    with pytest.raises(StoreError, match=r"run 1, episode 5, simulated again from the run's last snapshot, "
                                         r"differs from its record \(its return"):
        simulate(ProtocolFile(text, "p.toml"), tmp_path, resume=True, progress=False)
    assert every_table(path) == before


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
