"""A protocol's runs as ready parts for the step loop: each catalogue builds its own.

The task comes from the task registry, the feature map from the approximators and the task's
defaults, the learner from the learners' catalogue, the simulated participants from theirs; this
module only reads the protocol to say which, and hands the parts to a
:class:`~study.running.batch.Batch`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

from study.approximators import FeatureMap, RBFGrid, boxes, task_features
from study.credit import credits
from study.interfaces import FeedbackSource, Learner
from study.learners.catalogue import Context
from study.participants import simulated_participants
from study.participants.gesture import latency_steps
from study.protocol.plan import Job
from study.protocol.schema import ConditionBase, Protocol
from study.running.batch import Batch
from tasks import Task, control_period


def condition_features(protocol: Protocol, condition: ConditionBase, task: Task) -> FeatureMap | None:
    """What the condition's learner learns over: the protocol's RBF grid or the task's feature
    map, the task's boxes, or nothing (:attr:`~study.learners.catalogue.LearnerKind.features`)."""
    needs = condition.kind.features
    if needs == "boxes":
        return boxes(task)
    if needs is None:
        return None
    if protocol.features is not None:
        return RBFGrid(tuple(np.array(c) for c in protocol.features.centres))
    return task_features(task)


def condition_credit(protocol: Protocol, condition: ConditionBase, task: Task, person: bool) -> np.ndarray:
    """The credits c_k of the condition's learner for the task's control period (3.2); a gesture
    recogniser's latency comes on top of the participant's delay."""
    period = control_period(task)
    credit = credits(condition.credit_delay(person), period)
    if condition.interface == "gesture":
        credit = np.concatenate([np.zeros(latency_steps(protocol.participants.gesture.latency_s, period)), credit])
    return credit


def build_learner(protocol: Protocol, condition: ConditionBase, task: Task, n_runs: int,
                  person: bool = False) -> Learner | None:
    """A batch of ``n_runs`` of the condition's learner (None for teleoperation)."""
    context = Context(task, condition_features(protocol, condition, task),
                      condition_credit(protocol, condition, task, person), n_runs, condition.advised_episodes)
    return condition.kind.build(condition.params, context)


def build_participants(protocol: Protocol, condition: ConditionBase, task: Task, jobs: list[Job],
                       oracle: Callable[[np.ndarray], np.ndarray] | None = None,
                       people: Mapping[tuple[int, str, str], object] | None = None) -> FeedbackSource | None:
    """The simulated participants of a condition's runs (None for an autonomous learner), their
    teacher following ``oracle`` when given (else the task's), each with its own model where
    ``people`` has one (:func:`study.running.people.draw_people`)."""
    kind = condition.kind
    gesture = protocol.participants.gesture if condition.interface == "gesture" else None
    session = (np.array([j.session_episodes for j in jobs]), np.array([j.session_episodes + j.episodes for j in jobs]))
    return simulated_participants(kind.signal, task, len(jobs), teacher=own_models(condition, "teacher", jobs, people),
                                  operator=own_models(condition, "operator", jobs, people),
                                  experience=np.array([j.experience for j in jobs]), discrete=kind.discrete,
                                  gesture=gesture, oracle=oracle, demonstrator=protocol.participants.demonstrator,
                                  session=session)


def own_models(condition: ConditionBase, role: str, jobs: list[Job], people: Mapping | None):
    """The condition's model for ``role`` (None if it has none): shared by every run, or, when
    it names a population or a profile, each run's participant's as drawn."""
    model = getattr(condition, role, None)
    if model is None or (model.population is None and model.profile is None):
        return model
    missing = [j.participant for j in jobs if (j.participant_index, condition.id, role) not in (people or {})]
    if missing:
        raise ValueError(f"{condition.id}: the {role} models of {', '.join(missing)} were not drawn from "
                         f"{model.population or model.profile}")
    return [people[j.participant_index, condition.id, role] for j in jobs]


def build_batch(protocol: Protocol, jobs: list[Job], run_ids: list[int], source: FeedbackSource | None = None,
                oracle: Callable[[np.ndarray], np.ndarray] | None = None,
                people: Mapping[tuple[int, str, str], object] | None = None, snapshot_every: int = 1) -> Batch:
    """The step loop of runs of one condition and stage.

    Parameters
    ----------
    protocol : Protocol
        At the scale the runs run.
    jobs : list of Job
        The runs, all of one condition and stage.
    run_ids : list of int
        Their ids in the study file.
    source : FeedbackSource, optional
        A live participant (or the replay of one); the condition's simulated participants when
        left out. A live participant's credit follows a person's delay unless the protocol names one.
        A demonstration stage's runs keep every step in their traces: the learners of the stages
        after it start from them (:func:`study.running.simulate.starts`).
    oracle : callable, optional
        The simulated teacher's P_T when it follows a learned policy (``teacher.policy``).
    people : mapping, optional
        The simulated participants' own models, by (participant index, condition id, role), for
        a condition whose teacher or operator names a population or a profile.
    snapshot_every : int
        Keep the runs' state at every n-th episode and at their last: the protocol's
        ``[record] snapshot_every`` for simulated runs, which a resume re-simulates; 1, every
        episode's, for a live participant's.
    """
    condition = protocol.conditions[jobs[0].condition_index]
    task = protocol.task.make()
    if jobs[0].stage == "demonstration":  # the participants' paths are the actions, scored against what they copy
        shown = protocol.demonstrated_task()
        source = source or simulated_participants("demonstration", shown, len(jobs),
                                                  demonstrator=protocol.participants.demonstrator)
        return Batch(shown, None, source, "demonstration", [j.generator() for j in jobs],
                     np.array([j.episodes for j in jobs]), run_ids, trace_stride=1, snapshot_every=snapshot_every)
    evaluating = jobs[0].evaluates is not None  # frozen policies, no participant
    learner = build_learner(protocol, condition, task, len(jobs), person=source is not None)
    if evaluating:
        source = None
    elif source is None:
        source = build_participants(protocol, condition, task, jobs, oracle, people)
    return Batch(task, learner, source, None if evaluating else condition.kind.signal, [j.generator() for j in jobs],
                 np.array([j.episodes for j in jobs]), run_ids, protocol.record.trace_stride, evaluating,
                 condition.advised_episodes, snapshot_every)
