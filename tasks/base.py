"""What every task offers the platform, in two kinds.

A task is batched: ``state`` has shape ``(B, n)`` with one row per independent run. A live
participant is ``B = 1``; N simulated participants step together as one batch. Tasks know nothing
of learners, keyboards or databases.

- An **array task** (:class:`ArrayTask`) is a set of pure functions over batches of states,
  ``step(state, action) -> next state``: the state is an array the caller holds.
- An **engine task** (:class:`EngineTask`) holds its state in a physics engine (pybullet): it
  makes a :class:`tasks.world.World` of B runs that resets, steps, saves and restores them.

The platform steps both through a :class:`tasks.world.World` (:func:`tasks.world.world`), so that
nothing outside a task assumes a pure ``step``.

Each task declares, in one place, what the learners that run on it start from
(:class:`LearningDefaults`): its default feature map, its boxes for tabular learners and its
rows of learner parameters (Table 3.1 for the thesis's tasks). They are plain data: the
approximators and learners build themselves from them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal, Protocol

import numpy as np

if TYPE_CHECKING:
    from tasks.world import World


@dataclass(frozen=True)
class FeatureGrid:
    """The centres of a task's default feature map, per observation dimension.

    Attributes
    ----------
    centres : tuple of arrays
        Increasing centres per observation dimension, in the observation's units.
    kind : {"rbf", "takagi-sugeno", "promp"}
        Normalised Gaussian RBFs (:mod:`study.approximators.rbf`), the triangular fuzzy sets
        of a Takagi-Sugeno rule base (:mod:`study.approximators.takagi_sugeno`), or a movement
        primitive's basis of the phase, the first observation, with one function per centre: a
        ProMP's, the centres evenly spread over [0, 1]
        (:class:`study.approximators.primitives.TimeBasis`), or a DMP's, the centres the phases of
        evenly spaced times (:class:`study.approximators.primitives.PhaseBasis`).
    """

    centres: tuple[np.ndarray, ...]
    kind: Literal["rbf", "takagi-sugeno", "promp", "dmp"] = "rbf"


def evenly_spaced(low: list[float], high: list[float], counts: list[int]) -> tuple[np.ndarray, ...]:
    """Centres spread evenly from ``low`` to ``high`` in each dimension.

    >>> [c.tolist() for c in evenly_spaced([0.0], [1.0], [3])]
    [[0.0, 0.5, 1.0]]
    """
    return tuple(np.linspace(lo, hi, k) for lo, hi, k in zip(low, high, counts))


@dataclass(frozen=True)
class LearningDefaults:
    """What the learners on a task start from, unless a protocol says otherwise.

    Attributes
    ----------
    features : FeatureGrid or None
        The default feature map of the linear models; None: a protocol must give ``[features]``.
    boxes : tuple of arrays or None
        Interior boundaries per observation dimension for tabular learners
        (:class:`study.approximators.boxes.Boxes`); None: no tabular learner runs here.
    params : mapping
        Learner name -> parameter values (Table 3.1 for the thesis's tasks). A learner that needs
        a value the task does not give, and the protocol neither, is refused at validation.
    """

    features: FeatureGrid | None = None
    boxes: tuple[np.ndarray, ...] | None = None
    params: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)


@dataclass(frozen=True)
class FeedbackKey:
    """One key of a corrective-feedback key map.

    Attributes
    ----------
    key : str
        pygame key name, as accepted by ``pygame.key.key_code`` (``"left"``, ``"a"``).
    dimension : int
        Index of the feedback channel the correction is on: the action dimension it moves, or in a
        task corrected in its task space (:class:`TaskSpaceTask`) the task-space axis.
    sign : int
        +1 asks for more of that action ("more force") or axis, -1 for less.
    meaning : str
        What the participant is told the key means.
    """

    key: str
    dimension: int
    sign: int
    meaning: str


@dataclass(frozen=True)
class DirectionKey:
    """One key of a corrective-feedback key map that asks to move the task's effector in a
    direction of its view, rather than for more or less of one action dimension.

    Which action that takes depends on the state, so the task maps the direction onto its
    actions in each state (:meth:`DirectedTask.correction`, an inverse-kinematics model): the
    pendulum's "move the pendulum more towards right, left, up, or down" becomes "apply more or
    less voltage to the motor" (thesis 4.4.2).

    Attributes
    ----------
    key : str
        pygame key name.
    direction : tuple of float
        ``(x, y)`` in the task's view, x to the right and y up.
    meaning : str
        What the participant is told the key means.
    """

    key: str
    direction: tuple[float, float]
    meaning: str


@dataclass(frozen=True)
class OperationKey:
    """One key of a teleoperation key map: while held, it sets one action dimension.

    Keys of different dimensions may be held together (the bicycle's torque and lean); a
    dimension with no key held gets 0.

    Attributes
    ----------
    key : str
        pygame key name.
    dimension : int
        Index of the action dimension the key drives.
    value : float
        The action it sets, in the task's action units.
    meaning : str
        What the participant is told the key does.
    """

    key: str
    dimension: int
    value: float
    meaning: str


class Task(Protocol):
    """What every task declares: the interface the teachers, the learners' catalogue and the
    participant window rely on."""

    name: str
    state_dim: int  # columns of the state; the observation may show fewer
    obs_dim: int
    action_dim: int
    action_names: tuple[str, ...]  # one short name per action dimension, for the participant's window
    action_low: np.ndarray  # shape (action_dim,)
    action_high: np.ndarray  # shape (action_dim,)
    obs_low: np.ndarray  # shape (obs_dim,)
    obs_high: np.ndarray  # shape (obs_dim,)
    dt: float  # simulated seconds per control step
    speed: float  # live pacing: the wall clock runs `speed` control steps per `dt` of display
    max_steps: int  # an episode is truncated after this many steps
    feedback_keys: tuple[FeedbackKey | DirectionKey, ...]  # DirectionKeys only in a DirectedTask
    operation_keys: tuple[OperationKey, ...]
    discrete_actions: np.ndarray  # shape (A, action_dim): the action set of discrete learners
    defaults: LearningDefaults
    return_label: str  # what an episode's return is, with its unit, for the figures' y-axes

    def oracle(self, obs: np.ndarray) -> np.ndarray:
        """A good policy P_T: observations (B, obs_dim) -> actions (B, action_dim)."""

    def draw(self, surface: Any, state: np.ndarray) -> None:
        """Draw one run's state, shape (state_dim,), on a pygame surface."""


class ArrayTask(Task, Protocol):
    """A task whose dynamics are pure functions over batches of states."""

    def initial_state(self, rng: np.random.Generator, n: int) -> np.ndarray: ...

    def step(self, state: np.ndarray, action: np.ndarray) -> np.ndarray: ...

    def observe(self, state: np.ndarray) -> np.ndarray: ...

    def reward(self, state: np.ndarray, action: np.ndarray, next_state: np.ndarray) -> np.ndarray: ...

    def terminated(self, state: np.ndarray) -> np.ndarray: ...


class EngineTask(Task, Protocol):
    """A task whose state lives in a physics engine."""

    def world(self, n_runs: int) -> World:
        """B = ``n_runs`` runs of the task in the engine, each at the engine's rest state until reset."""


def is_engine_task(task: Task) -> bool:
    """Whether the task holds its state in an engine (it makes its own :class:`~tasks.world.World`)."""
    return callable(getattr(task, "world", None))


def internal_model(task: Task):
    """A pure model ``(obs (B, n), action (B, D)) -> next obs`` of the task, where one exists: a
    task that offers one as ``predict`` (an engine task, or an array task whose state holds more
    than it shows), else an array task that observes its whole state is its own model; otherwise
    None."""
    if is_engine_task(task) or callable(getattr(task, "predict", None)):
        return getattr(task, "predict", None)
    if task.state_dim == task.obs_dim:
        return lambda obs, action: task.observe(task.step(obs, action))
    return None


def control_period(task: Task) -> float:
    """Wall-clock seconds between two control steps when the task runs live.

    A speed factor of 5 shows the same simulated second in a fifth of the time, so a human's
    reaction delay (in wall-clock seconds) spans five times as many control steps.
    """
    return task.dt / task.speed


class DirectedTask(Task, Protocol):
    """A task whose feedback keys mean directions of its effector (:class:`DirectionKey`)."""

    def correction(self, obs: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """The corrections h in {-1, 0, +1}, shape (B, action_dim), that move the effector toward
        ``direction`` (shape (2,), in the view) in observations of shape (B, obs_dim)."""


class EffectorTask(Task, Protocol):
    """A task whose simulated teacher watches its effector: per task-space axis, it compares where
    the effector is with where the task's reference movement has it at the same moment, as a
    person who sees the arm (and not its forcing terms) does (the via-point arms, 5.5.2)."""

    def effector(self, obs: np.ndarray) -> np.ndarray:
        """Where the effector is in observations (B, obs_dim); shape (B, K), K task-space axes."""

    def reference_effector(self, obs: np.ndarray) -> np.ndarray:
        """Where the reference movement has the effector at the same moment; shape (B, K)."""


class TaskSpaceTask(EffectorTask, Protocol):
    """A task corrected in its task space while it acts in another (its joints): a correction is
    one sign per task-space axis (its feedback keys' dimensions), which the learner maps onto the
    actions through the task (Algorithm 5.2, :meth:`action_error`)."""

    feedback_dim: int  # task-space axes, the channels of a correction
    feedback_names: tuple[str, ...]  # one short name per axis, for the participant's window

    def action_error(self, obs: np.ndarray, error: np.ndarray) -> np.ndarray:
        """The actions' error (B, action_dim) that moves the effector by ``error`` (B, K), a
        desired change in the task space, in observations (B, obs_dim)."""


def watches_effector(task: Task) -> bool:
    """Whether the task's simulated teacher judges its effector (:class:`EffectorTask`)."""
    return callable(getattr(task, "reference_effector", None))


def corrects_in_task_space(task: Task) -> bool:
    """Whether the task's corrections are in a task space other than its actions (:class:`TaskSpaceTask`)."""
    return callable(getattr(task, "action_error", None))


def feedback_dim(task: Task) -> int:
    """The channels of a correction: the task-space axes of a :class:`TaskSpaceTask`, else the
    action dimensions."""
    return task.feedback_dim if corrects_in_task_space(task) else task.action_dim


def feedback_names(task: Task) -> tuple[str, ...]:
    """The names of the channels of a correction (:func:`feedback_dim`)."""
    return task.feedback_names if corrects_in_task_space(task) else action_names(task)


class PlaceableTask(Task, Protocol):
    """A task in which the teacher moves an object during a live session (the ball of the 3-D
    dribbling, thesis 3.3.3: the teacher "has the capability of moving the ball inside the field,
    in order to obtain states that the teacher needs").

    A click on the task's view puts the object at the field point under the pointer; the
    ``placement_key`` puts it at :meth:`placement_ahead`. Field points are (x, y) in the task's
    units (metres).
    """

    placement_key: str  # pygame key name
    placement_meanings: tuple[str, str]  # what a click and the key do, for the key legend

    def place(self, state: np.ndarray, x: float, y: float) -> np.ndarray:
        """The states (shape (B, n)) with the object at rest at (x, y), clipped into the field."""

    def field_point(self, size: tuple[int, int], pixel: tuple[float, float]) -> tuple[float, float]:
        """The field point under ``pixel`` of a view of ``size`` pixels, as :meth:`draw` maps it."""

    def placement_ahead(self, state: np.ndarray) -> tuple[float, float]:
        """Where the key puts the object in one run's states (shape (1, n))."""


def action_names(task: Task) -> tuple[str, ...]:
    """The names of the task's action dimensions: its ``action_names``, else ``action 1``, ``action 2``, ...

    >>> from tasks import make_task
    >>> action_names(make_task("bicycle"))
    ('torque', 'lean')
    """
    names = tuple(getattr(task, "action_names", ()))
    return names if len(names) == task.action_dim else tuple(f"action {d + 1}" for d in range(task.action_dim))


def can_place(task: Task) -> bool:
    """Whether the teacher can move an object of ``task`` (:class:`PlaceableTask`)."""
    return all(callable(getattr(task, name, None)) for name in ("place", "field_point", "placement_ahead"))


class EvaluatedTask(Task, Protocol):
    """A task with fixed evaluation scenarios, for a protocol's evaluation stage (Figure 3.7)."""

    scenarios: int  # how many; numbered from 1
    metric_labels: dict[str, str]  # what each measure of episode_metrics is, for figures
    finished_measure: str  # the measure that is 1 when an episode reached its end before the time limit

    def scenario_states(self, scenario: int, n: int, rng: np.random.Generator) -> np.ndarray: ...

    def episode_metrics(self, states: np.ndarray) -> dict[str, float]:
        """Measures of one episode from its states, shape (T + 1, state_dim)."""
