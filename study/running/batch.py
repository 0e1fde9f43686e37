"""The step loop: the runs of one condition and stage, stepped together on one world.

The loop receives ready parts (:mod:`study.running.assembly` builds them from a protocol): the
task, the learner, and the participant (simulated ones here, a live one in :mod:`study.live`, a
batch of one). It steps them on a :class:`tasks.world.World`, so it works the same on an array
task and an engine task.

Within a batch every run keeps its own generator, episode counter and learner row, and a run's
arithmetic never mixes with another's, so a run gives the same numbers alone, in any batch, and
after a resume. When a run's episode ends, the loop hands its record (with its trace and the
learner's, the participant's and the generator's state) to be committed before drawing anything
for the next one. An episodic learner's roll-outs are episodes of this loop, asked for and told
about by its :class:`~study.running.rollouts.RolloutSchedule`.
"""

from __future__ import annotations

from collections.abc import Callable

import numba
import numpy as np

from study.errors import StudyError
from study.interfaces import (
    EpisodeRecord,
    FeedbackSource,
    Learner,
    SignalKind,
    Step,
    is_episodic,
    learns_per_step,
)
from study.running.rollouts import RolloutSchedule
from tasks import Task
from tasks.base import feedback_dim
from tasks.world import world


class DivergedError(StudyError, RuntimeError):
    """A run's numbers stopped being numbers; nothing of that episode is recorded."""


class Batch:
    """The runs of one condition and stage, stepped together.

    Parameters
    ----------
    task : Task
    learner : StepLearner or EpisodicLearner, optional
        None in a teleoperation condition: the participant's input is the action.
    source : FeedbackSource, optional
        The participants: simulated, live, or the replay of a live one; None for an autonomous
        learner and in evaluation.
    signal_kind : str or None
        What the source gives (:data:`study.interfaces.SignalKind`).
    generators : list of numpy.random.Generator
        One per run, spawned from the study seed (:meth:`study.protocol.plan.Job.generator`).
    planned : array of int, shape (B,)
        Episodes each run is to record.
    run_ids : list of int
        The runs' ids in the study file.
    trace_stride : int
        Keep every n-th step in the step traces; 0 keeps none.
    evaluating : bool
        The runs evaluate final policies: frozen, unadvised, from the task's scenarios in turn,
        each episode's states kept for the task's measures.
    advised_episodes : int, optional
        The participant's signal counts in each run's first this many episodes only.
    snapshot_every : int
        The study file keeps a run's state at every n-th episode and at its last
        (:attr:`~study.interfaces.EpisodeRecord.keep_snapshot`); every record carries it.
    """

    def __init__(self, task: Task, learner: Learner | None, source: FeedbackSource | None,
                 signal_kind: SignalKind | None, generators: list[np.random.Generator], planned: np.ndarray,
                 run_ids: list[int], trace_stride: int = 1, evaluating: bool = False,
                 advised_episodes: int | None = None, snapshot_every: int = 1):
        n = len(run_ids)
        self.task = task
        self.world = world(task, n)
        self.learner = learner
        self.source = source
        self.signal_kind = signal_kind
        self.evaluating = evaluating
        self.advised_episodes = advised_episodes
        self.snapshot_every = snapshot_every
        self.rollouts = RolloutSchedule(learner, n, evaluating) if is_episodic(learner) else None
        self.learns = learns_per_step(learner) and not evaluating
        self.run_ids = run_ids
        self.planned = np.asarray(planned)
        self.generators = generators
        self.episode = np.zeros(n, dtype=int)
        self.action = np.zeros((n, task.action_dim))
        self.steps = np.zeros(n, dtype=int)
        self.returns = np.zeros(n)
        self.feedback_steps = np.zeros(n, dtype=int)
        self.terminal = np.zeros(n, dtype=bool)
        self.stride = trace_stride
        self.trace = self._trace_buffers(n)
        # A learner that evaluates every step (PI²) is told each step's cost and observation.
        self.step_based = self.rollouts is not None and self.rollouts.step_based and not evaluating
        if self.step_based:
            self.step_rewards = np.zeros((n, task.max_steps))
            self.step_obs = np.zeros((n, task.max_steps, task.obs_dim))
        self.states = np.zeros((n, task.max_steps + 1 if evaluating else 0, task.state_dim))

    def _trace_buffers(self, n: int) -> dict[str, np.ndarray]:
        task = self.task
        shape = (n, task.max_steps) if self.stride else (n, 0)
        trace = {"obs": np.zeros((*shape, task.obs_dim), np.float32),
                 "action": np.zeros((*shape, task.action_dim), np.float32),
                 "reward": np.zeros(shape, np.float32)}
        if self.signal_kind == "correction":
            trace["feedback"] = np.zeros((*shape, feedback_dim(task)), np.int8)
        elif self.signal_kind == "evaluation":
            trace["feedback"] = np.zeros(shape, np.int8)
        elif self.signal_kind == "demonstration" and self.learner is not None:  # the one after the episode
            trace["feedback"] = np.zeros((*shape, task.action_dim), np.float32)
        return trace

    def parts(self) -> dict[str, object]:
        """The components whose state a snapshot keeps, by prefix."""
        named = (("learner", self.learner), ("source", self.source), ("rollouts", self.rollouts))
        return {name: part for name, part in named if part is not None}

    def resume(self, run: int, episodes_done: int, state: dict[str, np.ndarray], generator: dict) -> None:
        """Continue a run after its last committed episode."""
        self.episode[run] = episodes_done
        for name, part in self.parts().items():
            part.restore(run, {k.removeprefix(f"{name}."): v for k, v in state.items() if k.startswith(f"{name}.")})
        self.generators[run].bit_generator.state = generator

    def run(self, on_commit: Callable[[list[EpisodeRecord]], None],
            keep_going: Callable[[np.ndarray], bool] = lambda active: True, until: np.ndarray | None = None) -> None:
        """Step until every run has its planned episodes (or its ``until`` episodes, where that is
        fewer: a span of them), or until ``keep_going(active)`` is false for the runs still
        active; ``on_commit(records)`` persists finished episodes."""
        limit = self.planned if until is None else np.minimum(self.planned, until)
        for run in range(len(self.run_ids)):
            self.start_episode(run)
        active = self.episode < limit
        going = active.any() and keep_going(active)  # asked again only when an episode ends
        while going:
            done = self.step()
            if done.any():
                ended = np.flatnonzero(done & active)
                on_commit([self.record(run) for run in ended])
                self.episode[ended] += 1
                active = self.episode < limit
                for run in np.flatnonzero(done):
                    self.start_episode(run)
                going = active.any() and keep_going(active)

    def start_episode(self, run: int) -> None:
        rng = self.generators[run]
        scenario = int(self.episode[run]) % self.task.scenarios + 1 if self.evaluating else None
        self.world.reset(run, rng, scenario)
        if self.evaluating:
            self.states[run, 0] = self.world.states[run]
        self.action[run] = 0.0
        if self.source is not None:
            self.source.start_episode(run, rng, int(self.episode[run]))
        if learns_per_step(self.learner):
            self.learner.start_episode(run, rng)
        if self.rollouts is not None:
            self.rollouts.start(run, rng)
        self.steps[run], self.returns[run], self.feedback_steps[run] = 0, 0.0, 0

    def step(self) -> np.ndarray:
        """One control step of every run; returns where an episode ended."""
        obs = self.world.observe()
        if self.learner is None:  # teleoperation or a demonstration stage: the participant's input is the action
            action = signal = self.source.feedback(obs, self.action)
        else:
            action = self.learner.act(obs)
            signal = None if self.source is None else self._advice(self.source.feedback(obs, action))
        reward, self.terminal = self.world.step(action)
        ended = self.terminal | (self.steps + 1 >= self.task.max_steps)
        if self.learns:
            self.learner.learn(Step(obs, action, signal, reward, self.world.observe(), self.terminal, ended))
        if self.evaluating:
            self.states[np.arange(len(obs)), self.steps + 1] = self.world.states
        self._keep(obs, action, signal, reward)
        self.action = action
        return ended

    def _advice(self, signal: np.ndarray) -> np.ndarray:
        """The signal of the runs still in their advised episodes; nothing from the others."""
        if self.advised_episodes is None:
            return signal
        advising = self.episode < self.advised_episodes
        return np.where(advising.reshape(-1, *(1,) * (signal.ndim - 1)), signal, 0)

    def _keep(self, obs: np.ndarray, action: np.ndarray, signal: np.ndarray | None, reward: np.ndarray) -> None:
        """Add the step to the returns, the feedback counts and the traces."""
        if signal is not None and self.signal_kind != "demonstration":  # a demonstrated point is no feedback
            _count_given(self.feedback_steps, signal.reshape(len(obs), -1))
        if self.step_based:
            self.step_rewards[np.arange(len(obs)), self.steps] = reward
            self.step_obs[np.arange(len(obs)), self.steps] = obs
        if self.stride:
            values = {"obs": obs, "action": action, "reward": reward, "feedback": signal}
            for key, buffer in self.trace.items():
                _write_step(buffer.reshape(*buffer.shape[:2], -1), self.steps, values[key].reshape(len(obs), -1))
        self.returns += reward
        self.steps += 1

    def record(self, run: int) -> EpisodeRecord:
        """End the run's episode (the participant sees its return, a roll-out its cost) and
        return what is to be committed."""
        if not np.isfinite(self.returns[run]):
            raise DivergedError(f"run {self.run_ids[run]}, episode {self.episode[run] + 1}: the return is not a "
                                "number, so the learner or the task diverged; every earlier episode is recorded")
        episode_return = float(self.returns[run])
        if self.source is not None:
            self.source.end_episode(run, episode_return)
        length = int(self.steps[run])
        if self.rollouts is not None:
            steps = (-self.step_rewards[run, :length], self.step_obs[run, :length]) if self.step_based else None
            self.rollouts.finish(run, -episode_return, steps)
        if self.signal_kind == "demonstration" and self.learner is not None:  # after the episode, one more
            self.learner.imitate(run, self.task.demonstration_obs, self.source.demonstration(run))
        state = {f"{name}.{k}": v for name, part in self.parts().items() for k, v in part.snapshot(run).items()}
        trace = {k: v[run, :length:self.stride] for k, v in self.trace.items()} if self.stride else None
        metrics = self.task.episode_metrics(self.states[run, : length + 1]) if self.evaluating else {}
        episode = int(self.episode[run])
        kept = (episode + 1) % self.snapshot_every == 0 or episode + 1 >= self.planned[run]
        return EpisodeRecord(self.run_ids[run], episode, episode_return, length, int(self.feedback_steps[run]),
                             bool(self.terminal[run]), trace, self.stride, state,
                             self.generators[run].bit_generator.state, metrics=metrics, keep_snapshot=kept)

    def close(self) -> None:
        """Release the world (an engine's connection)."""
        self.world.close()


@numba.njit(cache=True)
def _count_given(counts: np.ndarray, signal: np.ndarray) -> None:
    """Add 1 to the count of each run whose signal (B, K) is not all 0, in place."""
    for b in range(signal.shape[0]):
        for k in range(signal.shape[1]):
            if signal[b, k] != 0:
                counts[b] += 1
                break


@numba.njit(cache=True)
def _write_step(buffer: np.ndarray, steps: np.ndarray, value: np.ndarray) -> None:
    """buffer[b, steps[b]] = value[b] for every run, cast to the buffer's type as numpy casts;
    buffer (B, T, X), value (B, X)."""
    for b in range(buffer.shape[0]):
        for i in range(buffer.shape[2]):
            buffer[b, steps[b], i] = value[b, i]

