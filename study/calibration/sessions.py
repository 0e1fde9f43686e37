"""The live steps of a study file: every step of every corrective run, rebuilt by replay.

A study file keeps a live run's seeds and input events, not all its steps (the traces keep every
``trace_stride``-th one). Replaying the run (:mod:`study.live.replay`) rebuilds each step exactly:
the observation s_t, the action a_t the agent took in it, and the correction h_t the
participant's keys gave at that step. Each replayed return is checked against the recorded one,
so a fit never rests on steps that differ from the session's.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from study.errors import StudyError
from study.live.replay import ReplaySource, play
from study.protocol.schema import Protocol
from study.running import build_batch, resume_recorded
from study.store import Store, StoreError


class CalibrationError(StudyError, RuntimeError):
    """A study file that cannot be calibrated: its participants gave too few corrections to fit."""


@dataclass(frozen=True)
class LiveEpisode:
    """One replayed episode of a corrective condition.

    Attributes
    ----------
    participant, condition, stage : str
    run, episode : int
        The run within its stage and the episode within its run (ε decays with the latter).
    obs : array, shape (T, n)
        s_t, the observation each step's action was taken in.
    action : array, shape (T, D)
        a_t.
    signal : array, shape (T, K)
        h_t in {-1, 0, 1} per feedback channel: what the keys gave at step t.
    """

    participant: str
    condition: str
    stage: str
    run: int
    episode: int
    obs: np.ndarray
    action: np.ndarray
    signal: np.ndarray


def corrective_episodes(store: Store, protocol: Protocol, participant: str) -> list[LiveEpisode]:
    """Every recorded episode of ``participant``'s runs of corrective conditions (practice and
    teaching stages), replayed step by step, in the order they were taken."""
    from study.live.session import condition_keymap, session_jobs

    sessions = store.sessions()
    ids, done = store.run_ids(), store.episodes_done()
    recorded = {(tuple(json.loads(row.spawn_key)), row.episode): row.episode_return
                for row in store.episodes().itertuples()}
    task = protocol.task.make()
    out = []
    for session in sessions[sessions.participant == participant].itertuples():
        for job in session_jobs(protocol, int(session.participant_index), participant, int(session.session)):
            condition = protocol.conditions[job.condition_index]
            run_id = ids.get(job.spawn_key)
            if condition.kind.signal != "correction" or job.evaluates is not None or not done.get(run_id, 0):
                continue
            source = ReplaySource(condition_keymap(condition, task), store.run_events(run_id))
            batch = build_batch(protocol, [job], [run_id], source=source)
            try:
                resume_recorded(batch, [job], store, ids, {})
                for episode in range(done[run_id]):
                    steps: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
                    record = play(batch, None, lambda obs, b: steps.append((obs[0], b.action[0], b.source.last[0])))
                    if record.episode_return != recorded[(job.spawn_key, episode)]:
                        raise StoreError(f"{store.path}: {job.participant} {job.condition} {job.stage} run "
                                         f"{job.run + 1} episode {episode + 1} does not replay as recorded; "
                                         "`study replay` shows it")
                    obs, action, signal = (np.array(column, dtype=float) for column in zip(*steps))
                    out.append(LiveEpisode(participant, job.condition, job.stage, job.run, episode, obs, action,
                                           signal))
                    batch.episode[0] += 1
            finally:
                batch.close()
    return out

