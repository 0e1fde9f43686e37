"""How much memory a protocol's largest batch needs, known before anything is allocated.

The runs of one condition and stage step together as one batch (:mod:`study.running.batch`),
so the largest batch bounds what a study needs at once. Its memory is measured, not guessed:
the learner and the simulated participants are built for one run and for two, and the arrays
they hold are added up, which gives what each further run costs; the step traces and the
evaluation states are counted from the task's sizes. A protocol whose largest batch would not fit
in this machine's memory is refused before its study file is made.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from study.participants.population import ROLES
from study.protocol.files import ProtocolError
from study.protocol.limits import MAX_PLANNED_RUNS
from study.protocol.plan import Job
from study.protocol.schema import ConditionBase, Protocol
from study.running.assembly import build_learner, build_participants


@dataclass(frozen=True)
class Batch:
    """The size of one batch: which condition and stage, how many runs, how many bytes."""

    condition: str
    stage: str
    runs: int
    bytes: int

    def describe(self) -> str:
        return f"{self.condition} · {self.stage}, {self.runs:,} runs: about {readable(self.bytes)}"


def largest_batch(protocol: Protocol, participants: int | None = None) -> Batch:
    """The batch of ``protocol`` (at the scale it runs) that needs the most memory."""
    count = participants or protocol.participants.simulated
    task = protocol.task.make()
    batches = []
    for c, condition in enumerate(protocol.conditions):
        per_run = _per_run_bytes(protocol, condition, c)
        if condition.autonomous:
            stages = [(protocol.analysed_stage, condition.runs, None)]
        else:
            stages = [(s, count * runs, taught) for s, runs, _, taught in protocol.condition_stages(condition)]
        for s, runs, taught in stages:
            evaluation = task.max_steps * task.state_dim * 8 if taught is not None else 0
            batches.append(Batch(condition.id, protocol.stages[s].kind, runs, runs * (per_run + evaluation)))
    return max(batches, key=lambda b: b.bytes)


def _per_run_bytes(protocol: Protocol, condition: ConditionBase, index: int) -> int:
    """What one more run of the condition holds: its learner's and participant's arrays (measured
    on batches of one and two runs) and its step trace."""
    task = protocol.task.make()

    def held(n: int) -> int:
        jobs = [Job("budget", 0, condition.id, index, 0, "teaching", 0, run, 1, 0) for run in range(n)]
        # A participant drawn from a population holds what the condition's own model holds.
        people = {(0, condition.id, role): getattr(condition, role) for role in ROLES if hasattr(condition, role)}
        parts = (build_learner(protocol, condition, task, n), build_participants(protocol, condition, task, jobs,
                                                                                 people=people))
        return array_bytes(parts)

    trace = task.max_steps * (task.obs_dim + 2 * task.action_dim + 1) * 4 if protocol.record.trace_stride else 0
    return max(held(2) - held(1), 0) + trace


def array_bytes(root: object) -> int:
    """The bytes of every numpy array reachable from ``root`` through attributes, lists, tuples
    and dicts, each array counted once."""
    seen, total, todo = set(), 0, [root]
    while todo:
        item = todo.pop()
        if id(item) in seen or item is None or isinstance(item, (str, bytes, int, float, bool, type)):
            continue
        seen.add(id(item))
        if isinstance(item, np.ndarray):
            total += item.nbytes
        elif isinstance(item, dict):
            todo += item.values()
        elif isinstance(item, (list, tuple, set)):
            todo += item
        elif hasattr(item, "__dict__"):
            todo += vars(item).values()
    return total


def machine_memory() -> int:
    """This machine's physical memory, in bytes."""
    return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")


def check_fits(protocol: Protocol, source: str, participants: int | None = None) -> Batch:
    """The largest batch; a ProtocolError (one line) if the plan has too many runs
    (:data:`~study.protocol.limits.MAX_PLANNED_RUNS`), or its largest batch needs more memory than
    this machine has."""
    runs, _ = protocol.planned(participants)
    if runs > MAX_PLANNED_RUNS:
        raise ProtocolError(f"{source}: with {participants} participants the plan has {runs:,} runs; a study may "
                            f"plan at most {MAX_PLANNED_RUNS:,}")
    batch = largest_batch(protocol, participants)
    available = machine_memory()
    if batch.bytes > 0.8 * available:
        raise ProtocolError(f"{source}: its largest batch ({batch.describe()}) needs more memory than this machine "
                            f"has ({readable(available)}); plan fewer participants, runs or steps")
    return batch


def readable(count: float) -> str:
    """Bytes as a person reads them: ``12.3 MB``, ``3.1 GB``."""
    units = ("B", "kB", "MB", "GB", "TB")
    power = min(int(np.log10(max(count, 1)) // 3), len(units) - 1)
    return f"{count / 1000**power:.3g} {units[power]}"
