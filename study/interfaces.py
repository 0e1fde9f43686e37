"""The interfaces shared by every learner, every feedback source and the step loop, and the
records of an episode.

**Step learners** learn at every control step. One control step of a batch of B runs, as the step
loop (:mod:`study.running.batch`) performs it on a :class:`tasks.world.World`::

    obs    = world.observe()                                  (B, n)
    action = learner.act(obs)                                 (B, D), the task's action units
    signal = source.feedback(obs, action)                     what the participant said
    reward, terminal = world.step(action);  ended = terminal or truncated
    learner.learn(Step(obs, action, signal, reward, world.observe(), terminal, ended))

In a teleoperation condition there is no learner: the source's answer *is* the action,
``action = source.feedback(obs, previous action)``.

**Episodic learners** (policy search) learn per roll-out, by ask and tell: ``ask`` gives the
parameters of the next M roll-outs; each roll-out is an episode of the step loop in which the
learner acts with one of them (``start_rollout``); once the M episodes are over, ``tell`` gives
the learner their costs. Whatever performs the roll-outs (a simulation, an engine, a person) the
learner is the same. A learner may be both: the hybrids of chapter 4 are corrected step by step
during their roll-outs, and update from the costs after M of them. How a roll-out's parameters
are chosen is the learner's :data:`Exploration`, which may change from roll-out to roll-out:

- ``sampled`` (Algorithm 4.2): the M parameter vectors are drawn at the update's first roll-out;
- ``guided`` (Algorithm 4.3): the update's first roll-out acts with θ_k; a roll-out the teacher
  corrected is followed by one that starts from its corrected parameters θ′, one without advice
  by a draw of N(θ_k, Σ_k); the update is told every θ′;
- ``coached`` (COACH alone, the first phase of SeqCOACH+PS): every roll-out continues from the
  last one's θ′, and nothing is told.

What a source says depends on its kind:

- ``correction``: h in {-1, 0, +1} per action dimension, shape (B, D) (COACH);
- ``evaluation``: a human reward in {-1, 0, +1}, shape (B,) (TAMER, ACTAMER);
- ``operation``: the action itself, shape (B, D) (teleoperation).

Autonomous learners (SARSA, policy search) have no source; their ``signal`` is None.

Randomness: when a run's episode starts, the step loop calls, in this order,
``world.reset(run, rng)``, ``source.start_episode(run, rng, episode)``,
``learner.start_episode(run, rng)`` and, for an episodic learner at the first roll-out of an
update, ``learner.ask(run, rng)`` (``learner.sample(run, rng, 1)`` for a guided roll-out after
one without advice), all with the run's own generator. A component draws its whole
episode's random numbers there (one block of ``max_steps`` rows), so a run's numbers do not
depend on which runs share its batch, and resuming from a snapshot continues exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Annotated, Literal, Protocol

import numpy as np
from annotated_types import Gt
from pydantic import BeforeValidator, ConfigDict, Strict

#: What a participant gives a learner; ``demonstration`` is a demonstration stage's, where the
#: participant's path is the action and the learners start from it afterwards.
SignalKind = Literal["correction", "evaluation", "operation", "demonstration"]
Exploration = Literal["sampled", "guided", "coached"]

#: The configuration of every parameter dataclass a protocol fills (a learner's, a participant
#: model's): unknown keys and infinities or NaN are refused. Its numbers are :data:`Number`,
#: :data:`Count` and :data:`Flag`.
PARAMETERS = ConfigDict(extra="forbid", use_attribute_docstrings=True, allow_inf_nan=False)

#: A number, a count and a switch as a protocol writes them: a string is not a number, a float is
#: not a count, 1 is not true. (Strict per value, not per dataclass: a strict dataclass would
#: refuse the table it is filled from.)
Number = Annotated[float, Strict()]
Count = Annotated[int, Strict()]
Flag = Annotated[bool, Strict()]


def per_dimension(value: object) -> object:
    """One value per action dimension: a protocol may write ``e = 0.5`` for a one-dimensional
    action, and writes a list (an array of TOML) for several."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return (value,)
    if isinstance(value, list):
        value = tuple(value)
    if isinstance(value, tuple) and not value:
        raise ValueError("needs one value per action dimension")
    return value


#: A positive value per action dimension, in the task's action units.
PerDimension = Annotated[tuple[Annotated[Number, Gt(0)], ...], BeforeValidator(per_dimension)]


@dataclass(frozen=True)
class Step:
    """What a learner learns from after one control step of the batch.

    Attributes
    ----------
    obs : array, shape (B, n)
    action : array, shape (B, D)
        The action executed.
    signal : array or None
        The participant's feedback this step: shape (B, D) for corrections, (B,) for a human
        reward, None for autonomous learners.
    reward : array, shape (B,)
        The task's reward.
    next_obs : array, shape (B, n)
    terminal : array of bool, shape (B,)
        The episode ended in a terminal state (a fall, the goal): no value beyond it.
    ended : array of bool, shape (B,)
        The episode ended, terminal or truncated; the next ``act`` starts a new episode.
    """

    obs: np.ndarray
    action: np.ndarray
    signal: np.ndarray | None
    reward: np.ndarray
    next_obs: np.ndarray
    terminal: np.ndarray
    ended: np.ndarray


class StepLearner(Protocol):
    """A batch of B learners, one per run, that learn at every control step."""

    def start_episode(self, run: int, rng: np.random.Generator) -> None:
        """Forget the run's within-episode memory (credit history, traces) and draw the
        episode's exploration noise from ``rng``."""

    def act(self, obs: np.ndarray) -> np.ndarray:
        """The actions (B, D) for observations (B, n)."""

    def learn(self, step: Step) -> None:
        """Update from the step just executed."""

    def snapshot(self, run: int) -> dict[str, np.ndarray]:
        """The run's learned state at an episode end, enough to continue exactly."""

    def restore(self, run: int, snapshot: dict[str, np.ndarray]) -> None: ...


@dataclass(frozen=True)
class Rollouts:
    """The M roll-outs of one update of an episodic learner, for one run.

    The per-step fields are for a learner that evaluates every step, whose ``step_based`` is true
    (PI², :mod:`study.learners.policy_search.pi2`); the others ignore them, and they default to
    None. They need every roll-out of the update to last the same T steps, as PI²'s movements do.

    Attributes
    ----------
    params : array, shape (M, P)
        The policy parameters each roll-out was performed with.
    costs : array, shape (M,)
        Each roll-out's cost: minus its return, the task's rewards being its negated costs.
    step_costs : array, shape (M, T), or None
        r_{m,t}, each step's cost: minus its reward (a terminal cost is part of the last step's).
    step_obs : array, shape (M, T, n), or None
        The observation each step acted on.
    step_params : array, shape (M, T, P), or None
        θ_{m,t}, the parameters each step acted with: a corrected roll-out's change from step to
        step (Algorithm 5.3 keeps them per step). None: every step acted with the roll-out's
        ``params``, as an uncorrected roll-out does.
    """

    params: np.ndarray
    costs: np.ndarray
    step_costs: np.ndarray | None = None
    step_obs: np.ndarray | None = None
    step_params: np.ndarray | None = None


class EpisodicLearner(Protocol):
    """A batch of B learners, one per run, that learn per roll-out (ask/tell).

    Attributes
    ----------
    rollouts_per_update : int
        M, the roll-outs between two updates.
    """

    rollouts_per_update: int

    def ask(self, run: int, rng: np.random.Generator) -> np.ndarray:
        """The parameters of the run's next M roll-outs, shape (M, P)."""

    def sample(self, run: int, rng: np.random.Generator, count: int) -> np.ndarray:
        """``count`` draws of the run's N(θ_k, Σ_k), shape (count, P)."""

    def exploration(self, run: int, rollout: int) -> Exploration:
        """How the run's roll-out number ``rollout`` (from 0) is chosen (see the module notes)."""

    def current(self, run: int) -> np.ndarray:
        """The run's current policy parameters, shape (P,): what an evaluation runs, frozen."""

    def start_rollout(self, run: int, params: np.ndarray) -> None:
        """Act with ``params`` (shape (P,)) in the run's next episode."""

    def act(self, obs: np.ndarray) -> np.ndarray:
        """The actions (B, D) of each run's roll-out policy for observations (B, n)."""

    def corrected(self, run: int) -> np.ndarray:
        """The parameters θ′ the run's roll-out ended with, shape (P,): its start's, unless a
        teacher corrected it."""

    def tell(self, run: int, rollouts: Rollouts) -> None:
        """Update the run's policy from its last M roll-outs."""

    def snapshot(self, run: int) -> dict[str, np.ndarray]: ...

    def restore(self, run: int, snapshot: dict[str, np.ndarray]) -> None: ...


Learner = StepLearner | EpisodicLearner


def is_episodic(learner: object) -> bool:
    """Whether a learner learns per roll-out (it asks and is told)."""
    return callable(getattr(learner, "ask", None))


def learns_per_step(learner: object) -> bool:
    """Whether a learner learns at every control step."""
    return callable(getattr(learner, "learn", None))


class FeedbackSource(Protocol):
    """What a batch of participants (or their stand-ins) says, once per control step."""

    kind: SignalKind

    def start_episode(self, run: int, rng: np.random.Generator, episode: int) -> None: ...

    def feedback(self, obs: np.ndarray, action: np.ndarray) -> np.ndarray:
        """The signal of this step (see the module notes for its shape)."""

    def end_episode(self, run: int, episode_return: float) -> None: ...

    def snapshot(self, run: int) -> dict[str, np.ndarray]: ...

    def restore(self, run: int, snapshot: dict[str, np.ndarray]) -> None: ...


# The records of an episode, as the store commits them.


@dataclass(frozen=True)
class InputEvent:
    """One raw input event of a live session.

    Attributes
    ----------
    step : int
        The control step (within the episode) it was applied at.
    time : float
        ``time.perf_counter()`` when it was polled, in seconds from the session's start.
    device : str
        ``keyboard``, ``gesture``, ``gamepad`` or ``mouse``.
    name : str
        The key's pygame name, the gesture's label, the button or axis.
    kind : str
        ``down``, ``up``, ``gesture``, ``axis`` ...
    """

    step: int
    time: float
    device: str
    name: str
    kind: str


@dataclass(frozen=True)
class EpisodeTiming:
    """How well a live episode kept its control rate; lateness and jitter in seconds."""

    period: float
    late_steps: int
    max_late: float
    jitter_p99: float


@dataclass
class EpisodeRecord:
    """Everything committed when an episode ends."""

    run_id: int
    episode: int
    episode_return: float
    length: int
    corrections: int
    terminated: bool
    trace: dict[str, np.ndarray] | None
    trace_stride: int
    state: dict[str, np.ndarray]
    generator: dict
    events: list[InputEvent] = field(default_factory=list)
    timing: EpisodeTiming | None = None
    metrics: dict[str, float] = field(default_factory=dict)
    keep_snapshot: bool = True
    """Whether the study file keeps ``state`` and ``generator`` (``[record] snapshot_every``)."""
