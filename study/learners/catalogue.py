"""The catalogue of learning conditions: for each learner name, its parameters, what its
participant gives it, what it needs from the task, and how a batch of it is built.

The protocol schema is generated from this catalogue, so a new learner is one entry here.

A learner's parameters that depend on the task have no default in its parameter class: they come
from the task's rows (:attr:`tasks.base.LearningDefaults.params`, Table 3.1 for the thesis's
tasks) or from the protocol, and a protocol that gives neither is refused when it is validated.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from pydantic.dataclasses import dataclass as params_dataclass

from study.approximators import FeatureMap
from study.interfaces import PARAMETERS, Learner, SignalKind
from study.learners import actamer, coach, imitation, sarsa, tamer
from study.learners.dribbling_hybrid import HybridCoach
from study.learners.policy_search import cem, hybrids, pi2, pibb
from tasks import Task
from tasks.base import corrects_in_task_space, feedback_dim

Rows = Mapping[str, Mapping[str, Any]]


@dataclass(frozen=True)
class Context:
    """What a learner is built from, besides its parameters.

    Attributes
    ----------
    task : Task
    features : feature map or None
        What the learner's :attr:`LearnerKind.features` asks for: the condition's feature map
        (the protocol's ``[features]``, else the task's), the task's boxes, or None.
    credit : array, shape (n,)
        Credits c_k for the control period at hand (:mod:`study.credit`).
    n_runs : int
    advised_episodes : int or None
        The episodes of each run in which the participant advises (the condition's); None for all.
    """

    task: Task
    features: FeatureMap | None
    credit: np.ndarray
    n_runs: int
    advised_episodes: int | None = None


def own_row(name: str) -> Callable[[Rows], dict]:
    """A learner's defaults are the task's row of its own name."""
    return lambda rows: dict(rows.get(name, {}))


def from_sarsa(*names: str) -> Callable[[Rows], dict]:
    """Defaults that are the task's SARSA(λ) learning rate: "The same learning rates of SARSA(λ)
    were used for TAMER and ACTAMER" (3.3)."""
    return lambda rows: {name: rows["sarsa"]["alpha"] for name in names} if "sarsa" in rows else {}


@dataclass(frozen=True)
class LearnerKind:
    """One learner of the catalogue.

    Attributes
    ----------
    params : type
        Its parameters, a pydantic dataclass: a protocol's ``[conditions.params]``.
    signal : str or None
        What its participant gives: ``correction``, ``evaluation``, ``operation`` (the participant
        acts, nothing learns), ``demonstration`` (one more after each episode), or None for an
        autonomous learner.
    build : callable
        ``build(params, context)`` -> the batch of learners (None for teleoperation).
    task_params : callable
        The task's rows (``task.defaults.params``) -> this learner's default parameters.
    features : {"features", "boxes"} or None
        What it learns over: the condition's feature map, the task's boxes, or nothing.
    discrete : bool
        It chooses among the task's ``discrete_actions`` (its evaluative teacher judges those).
    tasks : tuple of str, optional
        The only tasks it runs on; None for any.
    action_dims : callable
        The task -> how many action dimensions its parameters give a value for (``e``, ``sigma``):
        the task's, or fewer for a learner that acts on part of the action.
    advice_ends : bool
        It changes how it learns when the participant stops advising, so its condition must say
        when (``advised_episodes``).
    linear_policy : bool
        Its snapshots hold a linear policy θ over its features as ``mean``, which a simulated
        teacher can follow (``teacher.policy``).
    imitates : bool
        It can start from demonstrations (``imitate``): a demonstration stage's learners must.
    """

    params: type
    signal: SignalKind | None
    build: Callable[[object, Context], Learner | None]
    task_params: Callable[[Rows], dict] = lambda rows: {}
    features: Literal["features", "boxes"] | None = "features"
    discrete: bool = False
    tasks: tuple[str, ...] | None = None
    action_dims: Callable[[Task], int] = lambda task: task.action_dim
    advice_ends: bool = False
    linear_policy: bool = False
    imitates: bool = False


@params_dataclass(frozen=True, config=PARAMETERS)
class TeleoperationParams:
    """Teleoperation has no learner, hence no parameters: the participant's keys are the action."""


def _coach(p: coach.CoachParams, c: Context) -> coach.Coach:
    """COACH on the task's actions, or, on a task corrected in its task space, Algorithm 5.2's
    (:class:`~study.learners.coach.TaskSpaceCoach`)."""
    if corrects_in_task_space(c.task):
        return coach.TaskSpaceCoach(p, c.features, c.credit, c.n_runs, c.task.action_dim, c.task.action_error,
                                    c.task.obs_dim)
    return coach.Coach(p, c.features, c.credit, c.n_runs)


def correction_dims(kind: LearnerKind, task: Task) -> int:
    """How many values a learner's per-correction-channel parameter (COACH's ``e``) gives: the
    task-space axes of a task corrected in its task space, else as its other per-dimension ones."""
    return feedback_dim(task) if corrects_in_task_space(task) else kind.action_dims(task)


def _sarsa(p: sarsa.SarsaParams, c: Context) -> sarsa.Sarsa:
    return sarsa.Sarsa(p, c.features, c.task.discrete_actions, c.n_runs, c.task.max_steps)


def _sequential(p: hybrids.HybridParams, c: Context) -> hybrids.SequentialCoachSearch:
    return hybrids.SequentialCoachSearch(p, c.features, c.credit, c.task.action_low, c.task.action_high, c.n_runs,
                                         c.advised_episodes, _coach(p, c))


def _guided_pi2(p: hybrids.GuidedPi2Params, c: Context) -> hybrids.GuidedPi2:
    return hybrids.GuidedPi2(p, c.features, c.credit, c.task.action_low, c.task.action_high, c.n_runs, c.task.max_steps,
                             _coach(p, c))


def _simultaneous(p: hybrids.HybridParams, c: Context) -> hybrids.SimultaneousCoachSearch:
    return hybrids.SimultaneousCoachSearch(p, c.features, c.credit, c.task.action_low, c.task.action_high, c.n_runs,
                                           _coach(p, c))


LEARNERS: dict[str, LearnerKind] = {
    "coach": LearnerKind(coach.CoachParams, "correction", _coach, own_row("coach"), imitates=True),
    "tamer": LearnerKind(tamer.TamerParams, "evaluation",
                         lambda p, c: tamer.Tamer(p, c.features, c.credit, c.task.discrete_actions, c.n_runs),
                         from_sarsa("alpha"), discrete=True),
    "actamer": LearnerKind(actamer.ActamerParams, "evaluation",
                           lambda p, c: actamer.Actamer(p, c.features, c.credit, c.task.action_low, c.task.action_high,
                                                        c.n_runs, c.task.max_steps),
                           from_sarsa("alpha_critic", "alpha_actor")),
    "sarsa": LearnerKind(sarsa.SarsaParams, None, _sarsa, own_row("sarsa"), discrete=True),
    "sarsa-tabular": LearnerKind(sarsa.SarsaParams, None, _sarsa, own_row("sarsa"), features="boxes", discrete=True),
    "coach-hybrid": LearnerKind(coach.CoachParams, "correction", lambda p, c: HybridCoach(p, c.credit, c.n_runs),
                                own_row("coach-hybrid"), features=None, tasks=("dribbling-3d",),
                                action_dims=lambda task: 1),  # it learns v_x only
    "teleoperation": LearnerKind(TeleoperationParams, "operation", lambda p, c: None, features=None),
    "cem": LearnerKind(cem.CemParams, None,
                       lambda p, c: cem.CrossEntropy(p, c.features, c.task.action_low, c.task.action_high, c.n_runs),
                       linear_policy=True, imitates=True),
    "pibb": LearnerKind(pibb.PibbParams, None,
                        lambda p, c: pibb.Pibb(p, c.features, c.task.action_low, c.task.action_high, c.n_runs),
                        linear_policy=True, imitates=True),
    "pibb-cma": LearnerKind(pibb.PibbCmaParams, None,
                            lambda p, c: pibb.PibbCma(p, c.features, c.task.action_low, c.task.action_high, c.n_runs),
                            linear_policy=True, imitates=True),
    "pi2": LearnerKind(pi2.Pi2Params, None,
                       lambda p, c: pi2.Pi2(p, c.features, c.task.action_low, c.task.action_high, c.n_runs),
                       linear_policy=True, imitates=True),
    "imitation": LearnerKind(imitation.ImitationParams, "demonstration",
                             lambda p, c: imitation.Imitation(c.features, c.task.action_dim, c.n_runs), imitates=True),
    "seq-coach-ps": LearnerKind(hybrids.HybridParams, "correction", _sequential, own_row("coach"), advice_ends=True, imitates=True),
    "simu-coach-ps": LearnerKind(hybrids.HybridParams, "correction", _simultaneous, own_row("coach"), imitates=True),
    "pi2-coach": LearnerKind(hybrids.GuidedPi2Params, "correction", _guided_pi2, own_row("coach"), imitates=True),
}
