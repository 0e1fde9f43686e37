"""Replay a recorded live session: its seeds and its input events give back its episodes exactly.

Each run is rebuilt from the study file: its job (from the session's participant index and
number), a :class:`~study.running.batch.Batch` of one, and a :class:`ReplaySource` that re-delivers
the run's recorded input events at the control steps where they were applied, through the same
:class:`~study.live.mapping.Mapper` as the live session (a demonstration's, or the one drawn after
each episode of a condition of more demonstrations, its drawing's path,
:mod:`study.live.demonstrations`); the teacher's placements of the task's
object (``place`` events, :mod:`study.live.placing`) are re-applied to the state before their
steps, as live. The episodes run headless and as fast
as possible (or, with ``show``, in a window at the live pace), and each return is compared with
the recorded one, exactly. A session that was interrupted and resumed replays in one go: the
resume restored the learner exactly, so the replay matches too.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from study.interfaces import InputEvent, SignalKind
from study.live import placing
from study.live.demonstrations import DrawnDemonstrations, path_of
from study.live.mapping import InputMap, Mapper
from study.protocol.files import parse
from study.protocol.schema import Protocol
from study.running import Batch, build_batch, resume_recorded
from study.store import Store, StoreError
from tasks.base import can_place


class ReplaySource:
    """A run's recorded input events as a :class:`~study.interfaces.FeedbackSource` (B = 1).

    Parameters
    ----------
    keymap : InputMap
        The condition's key map, as in the live session.
    events : dict
        Episode -> its events in the order polled (:meth:`Store.run_events`).
    """

    def __init__(self, keymap: InputMap, events: dict[int, list[InputEvent]]):
        self.kind: SignalKind = keymap.kind
        self.mapper = Mapper(keymap)
        self.recorded = events
        self.by_step: dict[int, list[InputEvent]] = {}
        self.step = 0
        self.last = np.zeros((1, keymap.action_dim))

    def start_episode(self, run: int, rng: np.random.Generator, episode: int) -> None:
        self.step = 0
        self.by_step = {}
        for event in self.recorded.get(episode, []):
            self.by_step.setdefault(event.step, []).append(event)
        self.mapper.start_episode()

    def feedback(self, obs: np.ndarray, action: np.ndarray) -> np.ndarray:
        self.last = self.mapper.apply(self.by_step.get(self.step, []), obs)
        self.step += 1
        return self.last

    def placements(self) -> list[InputEvent]:
        """The placement events recorded for the coming step."""
        return [e for e in self.by_step.get(self.step, []) if e.kind == placing.PLACE]

    def end_episode(self, run: int, episode_return: float) -> None:
        pass

    def snapshot(self, run: int) -> dict[str, np.ndarray]:
        return self.mapper.snapshot()

    def restore(self, run: int, snapshot: dict[str, np.ndarray]) -> None:
        self.mapper.restore(snapshot)


def drawn(shown, events: dict[int, list[InputEvent]]) -> DrawnDemonstrations:
    """A run's drawings of the task ``shown``, each episode's path from its recorded mouse events."""
    source = DrawnDemonstrations(shown.max_steps, shown.action_dim)
    source.drawn = {episode: path_of(recorded, shown.max_steps, shown.from_pixels) for episode, recorded in events.items()}
    return source


@dataclass(frozen=True)
class ReplayedEpisode:
    """One episode replayed: where it is, the recorded and the replayed return, and (for a run's
    last recorded episode) whether the learner's and source's state at its end is the recorded
    snapshot."""

    label: str
    condition: str
    stage: str
    run: int
    episode: int
    recorded: float
    replayed: float
    same_snapshot: bool

    @property
    def matches(self) -> bool:
        return self.recorded == self.replayed and self.same_snapshot

    def line(self) -> str:
        verdict = "same" if self.matches else "DIFFERENT" + ("" if self.same_snapshot else " (learner state differs)")
        return (f"{self.label} {self.condition} {self.stage} run {self.run + 1} episode {self.episode + 1}: "
                f"recorded {self.recorded:g}, replayed {self.replayed:g}: {verdict}")


def live_sessions(store: Store, path: str | Path, participants: list[str] | None,
                  nothing: str) -> tuple[Protocol, pd.DataFrame]:
    """A study file's protocol and its live sessions (the named participants' only, if given);
    one line, ending with ``nothing``, where it holds none, and one naming who has none."""
    protocol = parse(store.meta()["protocol_text"], f"{path} (its protocol)")
    sessions = store.sessions()
    if sessions.empty:
        raise StoreError(f"{path} holds no live session (a study of simulated participants, or no session "
                         f"recorded yet): {nothing}")
    unknown = [p for p in participants or [] if p not in set(sessions.participant)]
    if unknown:
        held = ", ".join(dict.fromkeys(sessions.participant))
        raise StoreError(f"{path} has no session of {', '.join(unknown)}; it holds sessions of: {held}")
    return protocol, sessions if participants is None else sessions[sessions.participant.isin(participants)]


def replay_study(path: str | Path, participant: str | None = None, show: bool = False,
                 size: tuple[int, int] = (800, 600), report: Callable[[str], None] = print) -> list[ReplayedEpisode]:
    """Replay every recorded episode of the live sessions in ``path`` (one participant's, if given)."""
    from study.live.session import condition_keymap, session_jobs

    store = Store.open(path)
    try:
        protocol, sessions = live_sessions(store, path, None if participant is None else [participant],
                                           "there is nothing to replay")
        ids, done = store.run_ids(), store.episodes_done()
        task = protocol.task.make()
        recorded = {(tuple(json.loads(row.spawn_key)), row.episode): row.episode_return
                    for row in store.episodes().itertuples()}
        viewer = Viewer(size) if show else None
        out = []
        try:
            for session in sessions.itertuples():
                for job in session_jobs(protocol, int(session.participant_index), session.participant, int(session.session)):
                    run_id = ids.get(job.spawn_key)
                    episodes = done.get(run_id, 0)
                    if not episodes:
                        continue
                    condition = protocol.conditions[job.condition_index]
                    if job.evaluates is not None:
                        source = None
                    elif job.stage == "demonstration":
                        source = drawn(protocol.demonstrated_task(), store.run_events(run_id))
                    elif condition.kind.signal == "demonstration":  # a demonstration after each episode
                        source = drawn(task, store.run_events(run_id))
                    else:
                        source = ReplaySource(condition_keymap(condition, task), store.run_events(run_id))
                    batch = build_batch(protocol, [job], [run_id], source=source)
                    try:
                        resume_recorded(batch, [job], store, ids, {})
                        final, _ = store.last_snapshot(run_id)
                        for episode in range(episodes):
                            record = play(batch, viewer)
                            same = episode < episodes - 1 or _same(final, record.state)
                            result = ReplayedEpisode(job.participant, job.condition, job.stage, job.run, episode,
                                                     recorded[(job.spawn_key, episode)], record.episode_return, same)
                            report(result.line())
                            out.append(result)
                            batch.episode[0] += 1
                    finally:
                        batch.close()
        finally:
            if viewer is not None:
                viewer.close()
        return out
    finally:
        store.close()


def _same(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


def play(batch: Batch, viewer: Viewer | None, on_step: Callable[[np.ndarray, Batch], None] | None = None):
    """One episode of a batch of one, headless or shown at the live pace; its record.

    ``on_step(obs, batch)``, if given, sees every step: the observation the step's action was
    taken in, and the batch after it (its ``action`` and its source's ``last`` signal)."""
    batch.start_episode(0)
    movable = isinstance(batch.source, ReplaySource) and can_place(batch.task)
    if viewer is not None:
        viewer.start(batch)
    while True:
        if movable:
            batch.world.states = placing.apply(batch.task, batch.world.states, batch.source.placements())
        obs = batch.world.observe() if on_step is not None else None
        ended = batch.step()[0]
        if on_step is not None:
            on_step(obs, batch)
        if viewer is not None:
            viewer.frame(batch)
        if ended:
            return batch.record(0)


class Viewer:
    """Shows a replay in a window at the live pace."""

    def __init__(self, size: tuple[int, int]):
        from study.live.window import ParticipantWindow

        self.window = ParticipantWindow(size, title="coach-study replay")
        self.clock = None

    def start(self, batch: Batch) -> None:
        from study.live.clock import ControlClock
        from study.live.window import FeedbackDisplay, Status
        from tasks import control_period

        self.clock = ControlClock(control_period(batch.task))
        self.status = Status("replay", f"run {batch.run_ids[0]}", episode=str(int(batch.episode[0]) + 1))
        self.feedback = FeedbackDisplay.of(batch.signal_kind, batch.task)
        self.clock.start()

    def frame(self, batch: Batch) -> None:
        import pygame

        pygame.event.pump()
        now = self.clock.timer()
        if batch.source is not None:
            self.feedback.update(batch.source.last, now)
        self.status.seconds = int(batch.steps[0]) * batch.task.dt
        if self.clock.frame_due():
            self.window.show_task(batch.task, batch.world.states[0], self.status, self.feedback, now)
            self.clock.drawn(now)
        self.clock.tick()

    def close(self) -> None:
        self.window.close()
