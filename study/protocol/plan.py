"""The plan: every run a protocol asks for, each with its own seed.

A run is one (participant, condition, stage, run) cell. Its generator is spawned from the study
seed with the spawn key (participant, condition, stage, run), indices into the protocol's lists,
so a run's random numbers do not depend on how many participants there are, on the order in
which runs execute, or on which runs share a batch. A demonstration stage's runs are spawned with
condition 0 whatever their condition: a participant demonstrates the same way in every condition,
as the thesis's participants gave one set of demonstrations for all three policies (5.5.1).
A participant's parameters drawn from a population have generators of their own, on a branch no
run's key reaches (:func:`participant_generator`).
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np

from study.participants.population import ROLES
from study.protocol.schema import Protocol


@dataclass(frozen=True)
class Job:
    """One run of the plan."""

    participant: str
    participant_index: int
    condition: str
    condition_index: int
    position: int  # where the condition falls in this participant's order, from 0
    stage: str
    stage_index: int
    run: int
    episodes: int
    seed: int
    experience: int = 0  # episodes this participant already did in this condition (practice first)
    evaluates: int | None = None  # an evaluation run: the stage index of the teaching run it evaluates
    demonstrated: int | None = None  # a learning run that starts from the demonstrations of that stage
    demonstrator: tuple[int, int] | None = None  # an autonomous run's: whose, (participant, condition)
    session_episodes: int = 0  # episodes this participant acted in before this run, in any condition

    @property
    def evaluated_key(self) -> tuple[int, int, int, int]:
        """The spawn key of the teaching run an evaluation run evaluates."""
        return (self.participant_index, self.condition_index, self.evaluates, self.run)

    @property
    def spawn_key(self) -> tuple[int, int, int, int]:
        return (self.participant_index, self.condition_index, self.stage_index, self.run)

    @property
    def demonstrations_key(self) -> tuple[int, int, int, int]:
        """The spawn key of the demonstration run a learning run starts from (the stage has one):
        its participant's, or for an autonomous run its demonstrator's."""
        participant, condition = self.demonstrator or (self.participant_index, self.condition_index)
        return (participant, condition, self.demonstrated, 0)

    def generator(self) -> np.random.Generator:
        key = self.spawn_key if self.stage != "demonstration" else (self.participant_index, 0, self.stage_index, self.run)
        return np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=key))


#: The first word of the spawn keys of a participant's own draws, its parameters from a
#: population: no participant index reaches it (at most MAX_PARTICIPANTS), so no run has its key.
PARTICIPANT_BRANCH = 2**32 - 1


def participant_generator(seed: int, participant_index: int, role: str, name: str) -> np.random.Generator:
    """The generator of one parameter of a participant's model, drawn once from its population:
    spawned from the study seed with the key (PARTICIPANT_BRANCH, participant, role, CRC-32 of the
    parameter's name), the same in every condition and stage, and apart from every run's."""
    key = (PARTICIPANT_BRANCH, participant_index, ROLES.index(role), zlib.crc32(name.encode()))
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=key))


def williams_rows(n: int) -> list[list[int]]:
    """A Williams design: every condition precedes every other equally often.

    For even n, n rows; for odd n, the n rows and their reverses. Row 0 is
    0, 1, n-1, 2, n-2, ...; row r adds r to it modulo n.
    """
    first, low, high = [0], 1, n - 1
    while len(first) < n:
        first.append(low)
        low += 1
        if len(first) < n:
            first.append(high)
            high -= 1
    rows = [[(c + r) % n for c in first] for r in range(n)]
    return rows if n % 2 == 0 else rows + [row[::-1] for row in rows]


def condition_order(protocol: Protocol, participant_index: int) -> list[int]:
    """Indices of the conditions with a participant, in the order this participant meets them."""
    taught = [i for i, c in enumerate(protocol.conditions) if not c.autonomous]
    if protocol.order.scheme == "fixed" or not taught:  # a study of autonomous learners has no order
        return taught
    rows = williams_rows(len(taught))
    return [taught[i] for i in rows[participant_index % len(rows)]]


def participant_label(index: int) -> str:
    """BIDS-style label of a simulated participant: sub-sim01, sub-sim02, ..."""
    return f"sub-sim{index + 1:02d}"


#: The participant label of autonomous learners' runs, which belong to no participant.
AUTONOMOUS = "autonomous"


def build_plan(protocol: Protocol, participants: int | None = None) -> list[Job]:
    """Every run of the study: participant by participant in each one's condition order, then the
    autonomous learners' runs (one set for the study, in the analysed stage).

    After a demonstration stage, autonomous run r starts from the demonstrations of participant
    r modulo the participants (as the thesis's policy search started from a person's
    demonstration, 5.5.3), those the participant gave for the first condition with participants,
    which are the same in every condition."""
    count = participants or protocol.participants.simulated
    jobs = [job for p in range(count) for job in participant_jobs(protocol, p)]
    analysed, demonstrated = protocol.analysed_stage, protocol.demonstration_stage
    taught = next((c for c, condition in enumerate(protocol.conditions) if not condition.autonomous), None)
    for c, condition in enumerate(protocol.conditions):
        if condition.autonomous:
            episodes = condition.episodes or protocol.stages[analysed].episodes
            jobs += [Job(AUTONOMOUS, 0, condition.id, c, 0, protocol.analysis.stage, analysed, run, episodes,
                         protocol.study.seed, demonstrated=demonstrated,
                         demonstrator=None if demonstrated is None else (run % count, taught))
                     for run in range(condition.runs)]
    return jobs


def participant_jobs(protocol: Protocol, p: int) -> list[Job]:
    """One participant's runs, in the order they take them."""
    jobs, session = [], 0
    for position, c in enumerate(condition_order(protocol, p)):
        condition, experience = protocol.conditions[c], 0
        for s, runs, episodes, taught in protocol.condition_stages(condition):
            kind = protocol.stages[s].kind
            demonstrated = protocol.demonstration_stage if kind in ("practice", "teaching") else None
            for run in range(runs):
                jobs.append(Job(participant_label(p), p, condition.id, c, position, kind, s, run, episodes,
                                protocol.study.seed, 0 if taught is not None else experience, taught, demonstrated,
                                session_episodes=session))
                if taught is None and kind != "demonstration":
                    experience += episodes
                if taught is None:  # an evaluation run's policy acts alone
                    session += episodes
    return jobs
