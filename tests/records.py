"""Study files for the tests: made-up returns, for the tests of the pages (a shipped protocol's
plan, every run of it recorded with the returns a function gives, nothing simulated, so that a
page of many studies is built in seconds and its numbers can be worked out by hand); and the
records of a simulated study file, read as they are, for the tests that compare two of them."""

import sqlite3
from collections.abc import Callable
from pathlib import Path

from study.interfaces import EpisodeRecord
from study.protocol.files import load
from study.protocol.plan import Job, build_plan
from study.protocol.scale import scaled
from study.running import study_path
from study.running.provenance import provenance
from study.store import Store

PROTOCOLS = Path(__file__).parents[1] / "protocols"


def write_study(name: str, out: Path, returns: Callable[[Job, int], float], participants: int = 2,
                scale: str = "quick") -> Path:
    """Record ``protocols/<name>.toml`` at ``scale`` with ``participants`` into ``out``, episode
    ``e`` (from 0) of run ``job`` returning ``returns(job, e)``; returns the study file."""
    source = load(PROTOCOLS / f"{name}.toml")
    path = study_path(source.protocol, out, scale)
    store = Store.create(path, provenance(source, participants, scale))
    try:
        jobs = build_plan(scaled(source.protocol, scale), participants)
        ids = store.add_runs(jobs)
        store.commit([EpisodeRecord(ids[j.spawn_key], e, float(returns(j, e)), 1, 0, False, None, 0, {}, {})
                      for j in jobs for e in range(j.episodes)])
    finally:
        store.close()
    return path


def episode_table(path):
    """A study file's episodes and snapshots, every column, in run and episode order."""
    db = sqlite3.connect(path)
    rows = db.execute("SELECT * FROM episodes ORDER BY run_id, episode").fetchall()
    snapshots = db.execute("SELECT run_id, episode, state, generator FROM snapshots ORDER BY run_id, episode").fetchall()
    db.close()
    return rows, snapshots


def every_table(path):
    """Every table of a study file but the simulations' log (wall times), each as the sorted
    list of its rows; the meta table without the time the file was created."""
    db = sqlite3.connect(path)
    names = [name for (name,) in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")
             if name != "simulations"]
    tables = {name: sorted(db.execute(f"SELECT * FROM {name}").fetchall(), key=repr) for name in names}
    db.close()
    tables["meta"] = [row for row in tables["meta"] if row[0] != "created_utc"]
    return tables


def evaluated(episodes: int, record: str = "", evaluations: int = 7, participants: int = 2) -> str:
    """A small study with an evaluation stage: COACH taught to dribble in 3-D by simulated
    participants (2 runs of ``episodes`` episodes each), each run's final policy then evaluated
    for ``evaluations`` episodes; ``record`` is the [record] table's lines."""
    return f"""
[study]
name = "evaluated"
title = "teaching, then evaluation"
seed = 9

[task]
name = "dribbling-3d"
max_steps = 120

[[conditions]]
id = "coach-3d"
label = "COACH 3-D"
learner = "coach"

[[stages]]
kind = "teaching"
runs = 2
episodes = {episodes}

[[stages]]
kind = "evaluation"
episodes = {evaluations}

[participants]
simulated = {participants}

[record]
{record}
"""


def committed(study):
    """Episodes committed so far; 0 before the study file is ready. Opened read-only, so that
    polling never creates the file before the simulation does."""
    try:
        db = sqlite3.connect(f"{study.as_uri()}?mode=ro", uri=True)
        return db.execute("SELECT COUNT(*) FROM episodes").fetchone()[0]
    except sqlite3.Error:
        return 0
