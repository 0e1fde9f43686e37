"""A simulation on a Dask cluster: the records of a serial one, from many worker processes.

``study simulate --workers N`` starts a local cluster of N worker processes of one thread each
(:class:`distributed.LocalCluster`); ``--scheduler tcp://HOST:8786`` joins a running
dask.distributed cluster, whose workers may be on other machines with the same code and
libraries installed (a task refuses to run where they differ: :func:`code_fingerprint`).

Tasks
-----
A task is a batch of runs of one group (one condition and stage, as
:func:`study.running.simulate.groups` makes them) and a span of their episodes:
:func:`run_span`, a pure function of what the client sends it: the protocol at its scale, the
runs' jobs and ids, where each starts (:class:`~study.running.simulate.Start`: a kept snapshot's
arrays, its generator's state and the episodes done; or the demonstrations to imitate, or the
policy to evaluate), the episode each stops at, the policy their teacher follows and the
participants' drawn models. It returns the span's episode records, each with its trace and with
its state where the study file keeps one, and where each run continues. Within a task the runs
regroup as they finish, as in a serial simulation (:func:`~study.running.simulate.run_group`).
No worker reads or writes the study file: the client reads what tasks start from, and writes.

Spans and tasks
---------------
A span ends at the next multiple of :func:`span_length` episodes (or at the run's last): the
least multiple of ``[record] snapshot_every`` that is at least :data:`SPAN_EPISODES`. Its end is
a kept snapshot, so a task hands the next the state the study file keeps, and an interrupted
study resumes from there simulating nothing again; and a task is long enough (10 episodes by
default) that building its batch (the task, a pybullet connection, the learner) is small beside
it. A group's unfinished runs go as one task, and the runs of a task that has returned go on as
one task: a batch steps its runs together, and costs about as much a step for one run as for
tens (numpy's fixed cost per call dominates: 0.49 s for 3 episodes of one Cart-Pole COACH run,
0.88 s for 32 runs, here). They are cut into more tasks of consecutive runs only where workers
would otherwise wait: so every group that can start keeps a worker, and a group left alone, or
the last, spreads over the free workers. The earlier groups have priority on the workers.

Dependencies
------------
A group is submitted once every group it starts from is recorded: a learning run after a
demonstration stage starts from the demonstrations, an evaluation run from the final snapshot of
the teaching run it evaluates, a teacher that follows a learned policy from the records of that
condition (:func:`needed`). Those groups come before it in the serial order, which is the order
of the writes; groups that need nothing unrecorded run concurrently.

Writing
-------
Only the client writes the study file, in an order that depends neither on the workers nor on
which task ends first: group after group in the serial order, and within a group round after
round, round k being every run's span from episode k·L (L the span's length), in one
transaction, run by run in the group's order. A result that comes before its turn waits in
memory. Episodes simulated again after a run's last kept snapshot (a resumed study) are checked
against their records, as in a serial resume, and not written. A run that diverges ends its
task: the round it was in is written as far as it got, and the simulation stops, as a serial one
does, with every earlier episode recorded.

Failures
--------
A worker lost in mid-task (killed, out of memory, its machine gone) loses that task's work only:
the scheduler runs the task again on another worker from the same inputs, which give the same
records, and the client takes one result per task and commits it once. A task that loses
``distributed.scheduler.allowed-failures`` workers in a row (3 by default) stops the simulation,
everything committed kept: ``--resume`` continues it, on the cluster or serially.
"""

from __future__ import annotations

import asyncio
import functools
import hashlib
import importlib.metadata
import logging
import math
import platform
import signal
import warnings
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from distributed import (
    Client,
    Future,
    KilledWorker,
    LocalCluster,
    WorkerPlugin,
    as_completed,
    get_worker,
)
from distributed.comm import connect
from tqdm import tqdm

import study
import tasks
from study.errors import StudyError
from study.interfaces import EpisodeRecord
from study.protocol.plan import Job
from study.protocol.schema import Protocol
from study.running.batch import DivergedError
from study.running.simulate import (
    Start,
    followed_policy,
    groups,
    run_group,
    starts,
    unfinished,
    writer,
)
from study.running.teacher_policy import LinearPolicy
from study.store import Store

#: A span has at least this many episodes (:func:`span_length`).
SPAN_EPISODES = 10

#: Seconds to reach a scheduler (``--scheduler``) before giving up.
CONNECT_TIMEOUT = 5

#: The libraries whose versions a worker must share with the client, besides Python.
LIBRARIES = ("numpy", "scipy", "numba", "pybullet", "gymnasium", "dtaidistance")


class ClusterError(StudyError, RuntimeError):
    """A cluster that cannot be had, or a task that cannot be run on it."""


@contextmanager
def cluster(workers: int | None = None, scheduler: str | None = None) -> Iterator[Client]:
    """A Dask client: of a local cluster of ``workers`` processes of one thread each, started
    here and stopped on leaving, or of the running cluster whose scheduler is at ``scheduler``.
    A scheduler that does not answer within :data:`CONNECT_TIMEOUT` seconds is a
    :class:`ClusterError` (one line)."""
    local = client = None
    # An interruption cuts the client's waits short, and the cancelling callback Dask then leaves
    # on its event loop can fail there; tornado would log that with a traceback under the one
    # line the command prints. Everything else Dask reports comes through its own loggers.
    logging.getLogger("tornado.application").setLevel(logging.CRITICAL)
    try:
        if scheduler is not None:
            reachable(scheduler)
            client = Client(scheduler, timeout=CONNECT_TIMEOUT, set_as_default=False)
            check_workers(client)
        else:
            # Its HTTP server (health checks, and the dashboard where bokeh is installed) on a free
            # local port: never one another cluster of this machine has.
            local = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                 dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR)
            client = Client(local, set_as_default=False)
            client.register_plugin(LeaveInterruptsToTheClient())
    except BaseException as err:
        for part in (client, local):
            if part is not None:
                part.close()
        if isinstance(err, ClusterError) or not isinstance(err, (OSError, ValueError, RuntimeError)):
            raise
        if scheduler is not None:
            raise ClusterError(f"cannot reach the Dask scheduler at {scheduler}: {err}") from None
        raise ClusterError(f"cannot start {workers} local Dask workers: {err}") from None
    try:
        yield client
    finally:
        client.close()
        if local is not None:
            local.close()


class LeaveInterruptsToTheClient(WorkerPlugin):
    """A local worker ignores Ctrl-C, which the terminal sends its whole process group: the
    client stops, then stops its workers, instead of each printing its own traceback."""

    name = "coach-study-interrupts"
    idempotent = True

    def setup(self, worker) -> None:
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def check_workers(client: Client) -> None:
    """Refuse a cluster whose workers run other code than this process (:func:`code_fingerprint`),
    before anything is written; a worker that joins later is checked by its first task."""
    other = sorted(address for address, fingerprint in client.run(code_fingerprint).items()
                   if fingerprint != code_fingerprint())
    if other:
        raise ClusterError(different(other[0]))


def different(worker: str) -> str:
    """What is said of a worker whose code or libraries differ from the client's."""
    return (f"the Dask worker at {worker} runs other code or libraries than this process (the study and tasks "
            f"packages, Python, {', '.join(LIBRARIES)}): install the same on every machine")


def reachable(scheduler: str) -> None:
    """Connect to the scheduler and hang up: an OSError (ValueError for a malformed address) if
    it does not answer in time. Checked before a client is made, because a client that could
    not connect reports it again, at length, when it is collected."""
    async def knock() -> None:
        comm = await connect(scheduler, timeout=CONNECT_TIMEOUT)
        await comm.close()
    asyncio.run(knock())


def worker_threads(client: Client) -> int:
    """The cluster's worker threads now (at least 1: tasks wait for workers to join)."""
    return max(1, sum(client.nthreads().values()))


def span_length(snapshot_every: int) -> int:
    """The episodes of a span: the least multiple of ``snapshot_every`` that is at least
    :data:`SPAN_EPISODES`, so that every span ends at a kept snapshot."""
    return snapshot_every * math.ceil(SPAN_EPISODES / snapshot_every)


def span_end(start: int, planned: int, length: int) -> int:
    """The episode count at which a run that has done ``start`` episodes ends its span."""
    return min(planned, (start // length + 1) * length)


@functools.cache
def code_fingerprint() -> str:
    """What a process's records depend on besides a task's inputs, as one sha256: the sources
    and data of the study and tasks packages, and the versions of Python and :data:`LIBRARIES`."""
    digest = hashlib.sha256()
    for package in (study, tasks):
        root = Path(package.__file__).parent
        for path in sorted(root.rglob("*")):
            if path.suffix in (".py", ".urdf", ".json") and "__pycache__" not in path.parts:
                digest.update(f"{path.relative_to(root.parent)}\0".encode() + path.read_bytes())
    versions = [f"python {platform.python_version()}"] + [f"{n} {importlib.metadata.version(n)}" for n in LIBRARIES]
    digest.update("\0".join(versions).encode())
    return digest.hexdigest()


@dataclass
class SpanResult:
    """What a task returns: its records in the order its batch finished them, where each run
    continues (None after a diverged run), and the divergence that stopped it, if one did."""

    records: list[EpisodeRecord]
    ends: list[Start] | None
    error: DivergedError | None = None


def run_span(fingerprint: str, protocol: Protocol, jobs: list[Job], run_ids: list[int], starts: list[Start],
             until: list[int], oracle: LinearPolicy | None, people: dict) -> SpanResult:
    """The task: the runs of one group from their ``starts`` until each has done its ``until``
    episodes, regrouped as they finish; a pure function of its arguments. Refused (a
    :class:`ClusterError`) on a worker whose :func:`code_fingerprint` is not the client's
    ``fingerprint``. A diverged run ends the task with the records before it."""
    if code_fingerprint() != fingerprint:
        raise ClusterError(different(get_worker().address))
    records: list[EpisodeRecord] = []
    try:
        ends = run_group(protocol, jobs, run_ids, starts, lambda new: records.extend(map(detached, new)), until,
                         oracle, people)
    except DivergedError as error:
        return SpanResult(records, None, error)
    return SpanResult(records, ends)


def detached(record: EpisodeRecord) -> EpisodeRecord:
    """The record as a task returns it: its trace copied out of the batch's buffers, which the
    next episodes overwrite, and its state only where the study file keeps it."""
    trace = None if record.trace is None else {k: v.copy() for k, v in record.trace.items()}
    return replace(record, trace=trace, state=record.state if record.keep_snapshot else {})


def needed(protocol: Protocol, group: list[Job], every: list[list[Job]]) -> set[int]:
    """The groups (indices into ``every``) whose records ``group`` starts from: the
    demonstrations its runs imitate, the teaching runs they evaluate, the condition whose
    learned policy their teacher follows."""
    keys = ({j.evaluated_key for j in group if j.evaluates is not None}
            | {j.demonstrations_key for j in group if j.demonstrated is not None})
    teacher = getattr(protocol.conditions[group[0].condition_index], "teacher", None)
    policy = None if teacher is None else teacher.policy
    return {g for g, other in enumerate(every) if any(j.spawn_key in keys or j.condition == policy for j in other)}


@dataclass
class Running:
    """A group on the cluster: its unfinished runs, where each continues, the records that wait
    their turn to be written, by (run, round), and the round to write next. Round k of a run is
    its span of episodes k·L to (k + 1)·L, L the span's length."""

    index: int
    jobs: list[Job]
    run_ids: list[int]
    starts: list[Start]
    oracle: LinearPolicy | None
    length: int
    first: list[int] = field(init=False)  # each run's first round here
    delivered: dict[tuple[int, int], list[EpisodeRecord]] = field(default_factory=dict)
    failed: dict[int, DivergedError] = field(default_factory=dict)
    round: int = field(init=False)

    def __post_init__(self):
        self.first = [start.episodes // self.length for start in self.starts]
        self.round = min(self.first, default=0)

    @property
    def last(self) -> int:
        """The group's last round (-1 for a group with nothing to run)."""
        return max(((job.episodes - 1) // self.length for job in self.jobs), default=-1)

    def expected(self, k: int) -> list[int]:
        """The runs (indices into ``jobs``) that have episodes in round ``k``, in the group's order."""
        return [i for i, job in enumerate(self.jobs) if self.first[i] <= k <= (job.episodes - 1) // self.length]


def run_on_cluster(client: Client, protocol: Protocol, jobs: list[Job], ids: dict, store: Store, done: dict,
                   people: dict, bar: tqdm) -> None:
    """Every group's unfinished runs as tasks on the client's cluster (see the module's text),
    their records written here as :func:`study.running.simulate.run_here` would write them."""
    Simulation(client, protocol, jobs, ids, store, done, people, bar).run()


class Simulation:
    """The client's side of a distributed simulation: it submits the tasks that dependencies
    allow, cut to keep the workers busy, and writes their results in order."""

    def __init__(self, client: Client, protocol: Protocol, jobs: list[Job], ids: dict, store: Store, done: dict,
                 people: dict, bar: tqdm):
        self.client, self.protocol, self.jobs, self.ids, self.store = client, protocol, jobs, ids, store
        self.done, self.people, self.bar = done, people, bar
        self.groups = groups(jobs)
        self.needs = [needed(protocol, group, self.groups) for group in self.groups]
        if any(n >= g for g, needs in enumerate(self.needs) for n in needs):
            raise RuntimeError("a group starts from one that comes after it in the order of the writes")
        self.length = span_length(protocol.record.snapshot_every)
        self.fingerprint = code_fingerprint()
        self.commit = writer(store, done, bar)
        self.running: dict[int, Running] = {}
        self.recorded: set[int] = set()  # groups whose every run is recorded
        self.tasks: dict[Future, tuple[Running, list[int], list[int]]] = {}  # group, runs, their rounds
        self.finished = as_completed(loop=client.loop)

    def run(self) -> None:
        """Write every group's records, round after round, as their tasks deliver them."""
        try:
            for cursor in range(len(self.groups)):
                self.start_ready()
                group = self.running[cursor]  # its needs come before it, so it has started
                while group.round <= group.last:
                    expected = group.expected(group.round)
                    if any((i, group.round) not in group.delivered and i not in group.failed for i in expected):
                        self.announce(group)
                        self.collect(next(self.finished))
                        continue
                    self.commit([r for i in expected for r in group.delivered.pop((i, group.round), [])])
                    if errors := [group.failed[i] for i in expected if i in group.failed]:
                        raise errors[0]
                    group.round += 1
                self.recorded.add(cursor)
                del self.running[cursor]
        finally:
            with suppress(OSError, TimeoutError):  # best done: a cluster out of reach drops them anyway
                self.client.cancel(list(self.tasks))

    def announce(self, group: Running) -> None:
        if group.jobs:
            self.bar.set_postfix_str(f"{group.jobs[0].condition} · {group.jobs[0].stage} · round {group.round + 1}"
                                     f"/{group.last + 1} · {len(self.tasks)} tasks")

    def start_ready(self) -> None:
        """Start every group not started whose needs are recorded."""
        ready = []
        for g, group in enumerate(self.groups):
            if g in self.running or g in self.recorded or not self.needs[g] <= self.recorded:
                continue
            todo = unfinished(group, self.ids, self.done)
            oracle = followed_policy(self.protocol, todo[0], self.jobs, self.ids, self.store) if todo else None
            self.running[g] = running = Running(g, todo, [self.ids[j.spawn_key] for j in todo],
                                                starts(todo, self.store, self.ids, self.done), oracle, self.length)
            if todo:
                ready.append((running, list(range(len(todo)))))
        self.submit(ready)

    def submit(self, ready: list[tuple[Running, list[int]]]) -> None:
        """Submit the next span of each group's runs given: each as one task, but where workers
        would otherwise wait, cut into more tasks of consecutive runs, the earlier groups' first.
        A task's batch costs nearly as much a step for one run as for tens (numpy's overhead), so
        runs are kept together unless a worker is free for them."""
        parts = [1] * len(ready)
        free = worker_threads(self.client) - len(self.tasks) - len(ready)
        while free > 0 and any(n < len(runs) for n, (_, runs) in zip(parts, ready)):
            for e, (_, runs) in enumerate(ready):
                if free > 0 and parts[e] < len(runs):
                    parts[e], free = parts[e] + 1, free - 1
        for n, (group, runs) in zip(parts, ready):
            for part in np.array_split(np.array(runs, dtype=int), n):
                self.submit_task(group, [int(i) for i in part])

    def submit_task(self, group: Running, runs: list[int]) -> None:
        jobs = [group.jobs[i] for i in runs]
        begun = [group.starts[i] for i in runs]
        participants = {j.participant_index for j in jobs}
        with warnings.catch_warnings():  # the runs' states are the task's inputs, however large: sent once
            warnings.filterwarnings("ignore", "Sending large graph", UserWarning)
            future = self.client.submit(
                run_span, self.fingerprint, self.protocol, jobs, [group.run_ids[i] for i in runs], begun,
                [span_end(start.episodes, job.episodes, self.length) for job, start in zip(jobs, begun)],
                group.oracle, {k: v for k, v in self.people.items() if k[0] in participants}, priority=-group.index,
                pure=False)
        self.tasks[future] = (group, runs, [start.episodes // self.length for start in begun])
        self.finished.add(future)

    def collect(self, future: Future) -> None:
        """Take a finished task's result (once), keep its records for their turn, and submit the
        next span of its runs that have episodes to go."""
        group, runs, rounds = self.tasks.pop(future)
        try:
            result = future.result()
        except KilledWorker:
            raise ClusterError(f"a task of {group.jobs[0].condition} · {group.jobs[0].stage} lost every worker it "
                               "ran on (killed, or out of memory), so the simulation stopped; every episode "
                               "written is kept, and --resume continues") from None
        by_run: dict[int, list[EpisodeRecord]] = {}
        for record in result.records:
            by_run.setdefault(record.run_id, []).append(record)
        for i, k in zip(runs, rounds):
            group.delivered[i, k] = by_run.get(group.run_ids[i], [])
        if result.error is not None:
            group.failed.update((i, result.error) for i in runs)
            return
        for i, end in zip(runs, result.ends):
            group.starts[i] = end
        if going := [i for i in runs if group.starts[i].episodes < group.jobs[i].episodes]:
            self.submit([(group, going)])
