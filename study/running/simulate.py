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
from collections.abc import Callable
from dataclasses import dataclass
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
             resume: bool = False, progress: bool = True, scale: str = "full", client=None) -> Path:
    """Run every planned run not yet recorded; returns the study file's path.

    The protocol runs at ``scale`` (see :mod:`study.protocol.scale`); the study file records its
    text as written. With a Dask ``client`` (:func:`study.running.distributed.cluster`) the runs
    are cut into tasks for its workers (:mod:`study.running.distributed`), which record the same;
    without one, they run here, group after group, and Dask is not imported.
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
            if client is None:
                run_here(protocol, jobs, ids, store, done, people, bar)
            else:
                from study.running.distributed import (
                    run_on_cluster,  # Dask only where it is asked for
                )

                run_on_cluster(client, protocol, jobs, ids, store, done, people, bar)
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


def groups(jobs: list[Job]) -> list[list[Job]]:
    """The plan's runs by condition and stage, in the order they run here: demonstrations first
    (every learning run after them, an autonomous one too, starts from them), then by condition
    and stage. What a group starts from is recorded by groups before it: the demonstrations, the
    teaching run an evaluation run evaluates, the condition whose policy a teacher follows
    (listed before it)."""
    key = lambda j: (j.stage != "demonstration", j.condition_index, j.stage_index)  # noqa: E731
    return [list(group) for _, group in itertools.groupby(sorted(jobs, key=key), key=key)]


def unfinished(jobs: list[Job], ids: dict, done: dict) -> list[Job]:
    """The jobs whose runs have episodes to go."""
    return [j for j in jobs if done.get(ids[j.spawn_key], 0) < j.episodes]


def run_here(protocol: Protocol, jobs: list[Job], ids: dict, store: Store, done: dict, people: dict,
             bar: tqdm) -> None:
    """Each group's unfinished runs as one batch in this process, regrouped as they finish
    (:func:`run_group`), each episode committed as it ends."""
    for group in groups(jobs):
        todo = unfinished(group, ids, done)
        if not todo:
            continue
        oracle = followed_policy(protocol, todo[0], jobs, ids, store)  # once per group
        announce = lambda runs: bar.set_postfix_str(f"{runs[0].condition} · {runs[0].stage} · {len(runs)} runs")  # noqa: E731
        run_group(protocol, todo, [ids[j.spawn_key] for j in todo], starts(todo, store, ids, done),
                  writer(store, done, bar), oracle=oracle, people=people, on_batch=announce)


def writer(store: Store, done: dict, bar: tqdm) -> Callable[[list[EpisodeRecord]], None]:
    """What commits finished episodes to the study file, in one transaction a call: the episodes
    recorded before (``done[run id]`` of them a run), simulated again after a run's last kept
    snapshot, are checked against their records and not written."""
    def commit(records: list[EpisodeRecord]) -> None:
        store.check_recorded([r for r in records if r.episode < done.get(r.run_id, 0)])
        new = [r for r in records if r.episode >= done.get(r.run_id, 0)]
        store.commit(new)
        bar.update(len(new))
    return commit


#: A batch stops once fewer than this share of its runs still have episodes to go; the rest
#: continue, exactly, as a smaller batch, so finished runs are not stepped for a slow one. They
#: continue from their state at their last episode, which the stopped batch hands on in memory
#: (the study file may not keep it), so regrouping simulates nothing again (:func:`run_group`).
REGROUP_BELOW = 0.5


def followed_policy(protocol: Protocol, job: Job, jobs: list[Job], ids: dict, store: Store) -> LinearPolicy | None:
    """The learned policy the job's simulated teacher follows, if its condition names one."""
    teacher = getattr(protocol.conditions[job.condition_index], "teacher", None)
    if teacher is None or teacher.policy is None:
        return None
    return teacher_policy(protocol, teacher.policy, jobs, ids, store)


@dataclass(frozen=True)
class Start:
    """Where a run of a batch starts, as plain data (a distributed simulation sends it to a
    worker): after ``episodes`` episodes, from their ``state`` (a snapshot's arrays) and
    ``generator``; or, a new run, from nothing or by imitating ``demonstrations`` (their
    observations and actions). An evaluation run starts after 0 episodes from the final state of
    the learner it evaluates."""

    episodes: int = 0
    state: dict[str, np.ndarray] | None = None
    generator: dict | None = None
    demonstrations: tuple[np.ndarray, np.ndarray] | None = None

    def apply(self, batch: Batch, run: int) -> None:
        """Start the batch's run here; the batch gets copies, so that the same start can begin
        the run again."""
        if self.state is not None:
            batch.resume(run, self.episodes, {k: v.copy() for k, v in self.state.items()}, self.generator)
        elif self.demonstrations is not None:
            batch.learner.imitate(run, *(a.copy() for a in self.demonstrations))


def starts(jobs: list[Job], store: Store, ids: dict, done: dict) -> list[Start]:
    """Where each job's run continues after its ``done[run id]`` recorded episodes: after its last
    kept snapshot (the episodes recorded after it are simulated again). A run with none starts
    as new: an evaluation run from the final policy of the teaching run it evaluates, a learning
    run after a demonstration stage from the demonstrations recorded."""
    recorded = store.episodes_done() if any(j.demonstrated is not None for j in jobs) else {}
    out = []
    for job in jobs:
        run_id = ids[job.spawn_key]
        latest = store.latest_snapshot(run_id) if done.get(run_id, 0) else None
        if latest is not None:
            episode, state, generator = latest
            out.append(Start(episode + 1, state, generator))
        elif job.evaluates is not None:
            taught, _ = store.last_snapshot(ids[job.evaluated_key])
            out.append(Start(0, {k: v for k, v in taught.items() if k.startswith("learner.")},
                             job.generator().bit_generator.state))
        elif job.demonstrated is not None:
            demonstration_run = ids[job.demonstrations_key]
            out.append(Start(demonstrations=demonstrations(store, demonstration_run,
                                                           recorded.get(demonstration_run, 0))))
        else:
            out.append(Start())
    return out


def resume_recorded(batch: Batch, jobs: list[Job], store: Store, ids: dict, done: dict) -> None:
    """Continue each run of a batch after its ``done[run id]`` recorded episodes (:func:`starts`)."""
    for run, start in enumerate(starts(jobs, store, ids, done)):
        start.apply(batch, run)


def demonstrations(store: Store, demonstration_run: int, count: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``count`` recorded demonstrations of a run, which a learner imitates: every step of
    each, its observation and the demonstrated action."""
    traces = [store.trace(demonstration_run, episode) for episode in range(count)]
    return (np.concatenate([t["obs"] for t in traces]).astype(float),
            np.concatenate([t["action"] for t in traces]).astype(float))


def run_batch(protocol: Protocol, jobs: list[Job], run_ids: list[int], starts: list[Start],
              on_commit: Callable[[list[EpisodeRecord]], None], until: list[int] | None = None,
              oracle: LinearPolicy | None = None, people: dict | None = None) -> list[Start]:
    """Run the jobs as one batch from their ``starts``, each until it has its planned episodes
    (or its ``until`` episodes), or until fewer than :data:`REGROUP_BELOW` of them have episodes
    to go (their episodes in progress are dropped); ``on_commit(records)`` takes the episodes
    each step finishes. Their simulated teacher follows ``oracle`` when given, and the
    participants drawn from a population have their ``people`` models
    (:func:`~study.running.people.draw_people`). Returns where each run continues: after the
    last episode it finished here, from that episode's state, or where it started."""
    batch = build_batch(protocol, jobs, run_ids, oracle=oracle, people=people,
                        snapshot_every=protocol.record.snapshot_every)
    ends = dict(zip(run_ids, starts))

    def commit(records: list[EpisodeRecord]) -> None:
        on_commit(records)
        for r in records:
            ends[r.run_id] = Start(r.episode + 1, r.state, r.generator)

    try:
        for run, start in enumerate(starts):
            start.apply(batch, run)
        batch.run(commit, keep_going=lambda active: active.mean() >= REGROUP_BELOW,
                  until=None if until is None else np.array(until))
    finally:
        batch.close()
    return [ends[run_id] for run_id in run_ids]


def run_group(protocol: Protocol, jobs: list[Job], run_ids: list[int], starts: list[Start],
              on_commit: Callable[[list[EpisodeRecord]], None], until: list[int] | None = None,
              oracle: LinearPolicy | None = None, people: dict | None = None,
              on_batch: Callable[[list[Job]], None] | None = None) -> list[Start]:
    """Run the jobs of one condition and stage from their ``starts`` until each has its planned
    episodes (or its ``until``): as one batch (:func:`run_batch`), then the runs it leaves as a
    smaller one, and so on, each from where the batch before left it; ``on_batch(jobs)`` is told
    each batch's runs. Returns where each run continues."""
    ends, limit = list(starts), until or [j.episodes for j in jobs]
    todo = [i for i, end in enumerate(ends) if end.episodes < limit[i]]
    while todo:
        if on_batch is not None:
            on_batch([jobs[i] for i in todo])
        left = run_batch(protocol, [jobs[i] for i in todo], [run_ids[i] for i in todo], [ends[i] for i in todo],
                         on_commit, [limit[i] for i in todo], oracle, people)
        for i, end in zip(todo, left):
            ends[i] = end
        todo = [i for i in todo if ends[i].episodes < limit[i]]
    return ends
