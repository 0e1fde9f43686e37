"""Simulate a protocol with simulated participants into a study file, and resume it.

Runs of one condition and stage step as one :class:`~study.running.batch.Batch`; each finished
episode is committed as it ends, so an interrupted study resumes exactly. A run's state is kept
at every ``[record] snapshot_every``-th episode and at its last: a resume continues each run from
its last kept state and simulates again the episodes recorded after it, writing nothing for them
but checking that each comes out as recorded.
"""

from __future__ import annotations

import itertools
import json
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
from tqdm import tqdm

from study.interfaces import EpisodeRecord
from study.protocol.files import ProtocolFile
from study.protocol.plan import Job, build_plan
from study.protocol.scale import scaled
from study.protocol.schema import Protocol
from study.running.assembly import build_batch
from study.running.batch import Batch
from study.running.budget import check_fits
from study.running.people import draw_people, parameter_rows
from study.running.provenance import git_commit, protocol_sha256, provenance
from study.running.teacher_policy import LinearPolicy, teacher_policy
from study.store import Store, StoreError


def study_path(protocol: Protocol, out_dir: str | Path, scale: str = "full") -> Path:
    """``<out>/<study name>.sqlite``; a quick-scale study is ``<name>-quick.sqlite``."""
    return Path(out_dir) / f"{protocol.study.name}{'' if scale == 'full' else '-' + scale}.sqlite"


def open_study(protocol_file: ProtocolFile, path: Path, participants: int | None, resume: bool,
               scale: str) -> tuple[Store, int]:
    """The study file to write, new or resumed (a study to resume that does not exist yet is
    started), and the number of participants."""
    if not resume or not path.exists():
        count = participants or scaled(protocol_file.protocol, scale).participants.simulated
        return Store.create(path, provenance(protocol_file, count, scale)), count
    store = Store.open(path, write=True)
    try:
        return store, resumable_count(store.meta(), protocol_file, path, participants, scale)
    except StoreError:
        store.close()
        raise


def resumable_count(meta: dict[str, str], protocol_file: ProtocolFile, path: Path, participants: int | None,
                    scale: str) -> int:
    """The number of participants of a study to resume; a StoreError if it was started otherwise."""
    if meta["protocol_sha256"] != protocol_sha256(protocol_file.text):
        raise StoreError(f"{path} was started from a different protocol text than {protocol_file.source}; "
                         "resume with the original protocol, or start a new study with another --out")
    recorded = json.loads(meta.get("protocol_files", "{}"))
    files = protocol_file.files
    changed = [name for name in sorted({*recorded, *files}) if recorded.get(name) != files.get(name)]
    if changed:
        raise StoreError(f"{path} was started with another text of {changed[0]} than {protocol_file.source} names now; "
                         "resume with the original file, or start a new study with another --out")
    if meta["scale"] != scale:
        raise StoreError(f"{path} was started at scale {meta['scale']}, not {scale}")
    count = int(meta["participants"])
    if participants not in (None, count):
        raise StoreError(f"{path} was started with {count} participants, not {participants}")
    return count


def simulate(protocol_file: ProtocolFile, out_dir: str | Path, participants: int | None = None,
             resume: bool = False, progress: bool = True, scale: str = "full") -> Path:
    """Run every planned run not yet recorded; returns the study file's path.

    The protocol runs at ``scale`` (see :mod:`study.protocol.scale`); the study file records its
    text as written.
    """
    path = study_path(protocol_file.protocol, out_dir, scale)
    protocol = scaled(protocol_file.protocol, scale)
    check_fits(protocol, protocol_file.source, participants)  # before the study file is made
    store, count = open_study(protocol_file, path, participants, resume, scale)
    started, clock, before = datetime.now(timezone.utc).isoformat(timespec="seconds"), time.perf_counter(), None
    try:
        jobs = build_plan(protocol, count)
        ids = store.add_runs(jobs)
        people = draw_people(protocol_file.populations, protocol.study.seed, jobs)
        store.add_parameters(parameter_rows(people, jobs))
        done = store.episodes_done()
        before = sum(done.values())
        total = sum(j.episodes for j in jobs)
        with tqdm(total=total, initial=sum(done.values()), unit="episode", disable=None if progress else True,
                  desc=protocol.study.name) as bar:
            # Demonstrations first: every learning run after them, an autonomous one too, starts from them.
            key = lambda j: (j.stage != "demonstration", j.condition_index, j.stage_index)  # noqa: E731
            for _, group in itertools.groupby(sorted(jobs, key=key), key=key):
                group = list(group)
                todo = [j for j in group if done.get(ids[j.spawn_key], 0) < j.episodes]
                oracle = followed_policy(protocol, group[0], jobs, ids, store) if todo else None  # once per group
                held: dict = {}
                while todo:
                    bar.set_postfix_str(f"{todo[0].condition} · {todo[0].stage} · {len(todo)} runs")
                    held = run_batch(protocol, todo, ids, done, store, bar, oracle, people, held)
                    done = store.episodes_done()
                    todo = [j for j in group if done.get(ids[j.spawn_key], 0) < j.episodes]
    finally:
        if before is not None:
            log_time(store, started, time.perf_counter() - clock, before)
        store.close()
    return path


def log_time(store: Store, started: str, seconds: float, before: int) -> None:
    """Log the simulation's wall time in the study file; a file that cannot take it (a full disk)
    keeps its records, and the error that stopped the simulation, if any, is the one reported."""
    try:
        store.log_simulation(started, seconds, sum(store.episodes_done().values()) - before, git_commit())
    except StoreError:
        pass


#: A batch stops once fewer than this share of its runs still have episodes to go; the rest
#: resume, exactly, as a smaller batch, so finished runs are not stepped for a slow one. They
#: resume from their state at their last episode, which the stopped batch hands on in memory
#: (the study file may not keep it), so regrouping simulates nothing again.
REGROUP_BELOW = 0.5


def followed_policy(protocol: Protocol, job: Job, jobs: list[Job], ids: dict, store: Store) -> LinearPolicy | None:
    """The learned policy the job's simulated teacher follows, if its condition names one."""
    teacher = getattr(protocol.conditions[job.condition_index], "teacher", None)
    if teacher is None or teacher.policy is None:
        return None
    return teacher_policy(protocol, teacher.policy, jobs, ids, store)


def run_batch(protocol: Protocol, jobs: list[Job], ids: dict, done: dict, store: Store, bar: tqdm,
              oracle: LinearPolicy | None = None, people: dict | None = None, held: dict | None = None) -> dict:
    """Run the jobs as one batch until they finish, or until fewer than :data:`REGROUP_BELOW`
    of them have episodes to go (their episodes in progress are dropped, and resumed later);
    their simulated teacher follows ``oracle`` when given, and the participants drawn from a
    population have their ``people`` models (:func:`~study.running.people.draw_people`).

    Episodes recorded before (``done``, by run id) that the runs simulate again, after their
    last kept snapshot, are checked against their records and not written. Returns, by run id,
    the last episode simulated here of each run that did not keep its snapshot, with its state
    and generator: the next batch, of the unfinished runs, starts from them (``held``)."""
    batch = build_batch(protocol, jobs, [ids[j.spawn_key] for j in jobs], oracle=oracle, people=people,
                        snapshot_every=protocol.record.snapshot_every)
    resume_recorded(batch, jobs, store, ids, done, held)
    last: dict[int, tuple[int, dict, dict]] = {}

    def commit(records: list[EpisodeRecord]) -> None:
        new = [r for r in records if r.episode >= done.get(r.run_id, 0)]
        store.check_recorded([r for r in records if r.episode < done.get(r.run_id, 0)])
        store.commit(new)
        bar.update(len(new))
        for r in records:
            last[r.run_id] = (r.episode, r.state, r.generator)
            if r.keep_snapshot:  # the study file has it
                del last[r.run_id]

    try:
        batch.run(commit, keep_going=lambda active: active.mean() >= REGROUP_BELOW)
    finally:
        batch.close()
    return last


def resume_recorded(batch: Batch, jobs: list[Job], store: Store, ids: dict, done: dict,
                    held: dict | None = None) -> None:
    """Continue each run of a batch after its ``done[run id]`` recorded episodes, from its state
    at the last of them that this process simulated (``held``: episode, state and generator by
    run id, as :func:`run_batch` returns them), or else at its last kept snapshot in the study
    file; the episodes recorded after that one are simulated again. A run with neither starts as
    new: an evaluation run from the final policy of the teaching run it evaluates, a learning run
    after a demonstration stage from the demonstrations."""
    recorded = store.episodes_done() if any(j.demonstrated is not None for j in jobs) else {}
    for run, job in enumerate(jobs):
        run_id = ids[job.spawn_key]
        latest = None
        if done.get(run_id, 0):
            latest = (held or {}).get(run_id)
            if latest is None or latest[0] != done[run_id] - 1:
                latest = store.latest_snapshot(run_id)
        if latest is not None:
            episode, state, generator = latest
            batch.resume(run, episode + 1, state, generator)
        elif job.evaluates is not None:
            taught, _ = store.last_snapshot(ids[job.evaluated_key])
            batch.resume(run, 0, {k: v for k, v in taught.items() if k.startswith("learner.")},
                         job.generator().bit_generator.state)
        elif job.demonstrated is not None:
            demonstrations = ids[job.demonstrations_key]
            start_from_demonstrations(batch, run, store, demonstrations, recorded.get(demonstrations, 0))


def start_from_demonstrations(batch: Batch, run: int, store: Store, demonstration_run: int, count: int) -> None:
    """The run's learner imitates the ``count`` recorded demonstrations of its participant: every
    step of each, its observation and the demonstrated action."""
    traces = [store.trace(demonstration_run, episode) for episode in range(count)]
    obs = np.concatenate([t["obs"] for t in traces]).astype(float)
    actions = np.concatenate([t["action"] for t in traces]).astype(float)
    batch.learner.imitate(run, obs, actions)
