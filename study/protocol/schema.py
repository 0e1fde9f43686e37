"""The protocol schema: what a study runs, as pydantic models.

A protocol is a TOML file. Its tables: ``[study]`` (name, seed), ``[task]``, optional
``[features]``, one ``[[conditions]]`` per learning condition, the ``[[stages]]`` every
condition goes through, ``[order]`` (counterbalancing), ``[participants]`` (and their teacher
model), ``[record]`` and ``[analysis]`` (the criterion and the thesis's claims).

The conditions are generated from the learners' catalogue (:mod:`study.learners.catalogue`), and
a condition's missing parameters come from the task's rows (:class:`tasks.base.LearningDefaults`):
what neither gives is an error here, naming the task, the learner and the setting.
"""

from __future__ import annotations

import difflib
from collections.abc import Collection
from typing import Annotated, Any, Literal, Union

from annotated_types import Ge, Gt, Le, Lt, MaxLen, MinLen
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationInfo,
    create_model,
    field_validator,
    model_validator,
)
from pydantic import Strict as PydanticStrict

from study.credit import PERSON_DELAY
from study.learners.catalogue import LEARNERS, LearnerKind, correction_dims
from study.participants.demonstrator import DemonstratorParams
from study.participants.gesture import GestureModel
from study.participants.teachers import TeacherModel
from study.participants.teleoperator import OperatorModel
from study.protocol.limits import (
    MAX_EPISODES,
    MAX_ITEMS,
    MAX_PARTICIPANTS,
    MAX_PLANNED_RUNS,
    MAX_RUNS,
    MAX_SECONDS,
    MAX_SEED,
    MAX_SPEED,
    MAX_STEPS,
    MAX_SUBSETS,
)
from tasks import TASKS, Task, make_task, task_class
from tasks.base import corrects_in_task_space, internal_model

Slug = Annotated[str, Field(pattern=r"^[a-z0-9][a-z0-9-]*$")]
TaskName = Literal[tuple(TASKS)]  # type: ignore[valid-type]


#: A count and a number as a protocol writes them: a string is not a number, a float is not a
#: count, true is not 1. (The tables' models are lax, so that a parameter dataclass can be filled
#: from a table; the dataclasses are strict themselves, :data:`study.interfaces.PARAMETERS`.)
Count = Annotated[int, PydanticStrict()]
Number = Annotated[float, PydanticStrict()]


class Strict(BaseModel):
    """A table of a protocol: unknown keys refused, no infinities or NaN, numbers strict
    (:data:`Count`, :data:`Number`)."""

    model_config = ConfigDict(extra="forbid", frozen=True, use_attribute_docstrings=True, allow_inf_nan=False)


class StudyInfo(Strict):
    name: Slug
    """File-safe study name; the study file is ``<name>.sqlite``."""
    title: str
    """One line for the report's heading."""
    seed: Annotated[Count, Ge(0), Le(MAX_SEED)]
    """The study seed: every run's generator is spawned from it."""
    description: str = ""
    """What the study reproduces, shown in the report."""


class TaskSpec(Strict):
    name: TaskName
    """Which task, by name."""
    speed: Annotated[Number, Gt(0), Le(MAX_SPEED)] = 1.0
    """Live pacing factor: 5 shows the simulation five times faster (3.3.2)."""
    max_steps: Annotated[Count, Gt(0), Le(MAX_STEPS)] | None = None
    """Episode limit; the task's own when left out."""
    symbol: str | None = None
    """The symbol a writing task writes (``letters-3dof``, ``letters-6dof``: a, c, l, m, p, s, z, 2,
    V or U); the task's own when left out."""

    @model_validator(mode="after")
    def _settings_of_the_task(self) -> TaskSpec:
        if self.symbol is not None:
            if "symbol" not in getattr(task_class(self.name), "__dataclass_fields__", {}):
                raise ValueError(f"{self.name} writes no symbol; 'symbol' is a setting of the writing tasks only")
            self.make()  # an unknown symbol is refused with the symbols there are
        return self

    def make(self) -> Task:
        """The task with these settings."""
        settings = {"max_steps": self.max_steps, "symbol": self.symbol}
        return make_task(self.name, speed=self.speed, **{k: v for k, v in settings.items() if v is not None})


class FeatureSpec(Strict):
    centres: Annotated[list[Annotated[list[Number], MinLen(2), MaxLen(MAX_ITEMS)]], MinLen(1), MaxLen(MAX_ITEMS)]
    """RBF centres per state dimension, increasing; σ is the spacing of the first two."""

    @field_validator("centres")
    @classmethod
    def _increasing(cls, centres: list[list[float]]) -> list[list[float]]:
        for d, c in enumerate(centres):
            if any(b <= a for a, b in zip(c, c[1:])):
                raise ValueError(f"the centres of dimension {d} must increase, got {c}")
        return centres


class ConditionBase(Strict):
    """What every condition states; each learner of :data:`study.learners.LEARNERS` adds its
    ``learner`` name, its ``params`` and, when a participant takes part, its ``teacher``."""

    id: Slug
    """Short name used in the records and the report."""
    label: str
    """Name shown in figures and tables."""
    instructions: str = ""
    """What participants are told about the feedback to give in this condition."""
    episodes: Annotated[Count, Gt(0), Le(MAX_EPISODES)] | None = None
    """Episodes per run in this condition, instead of the stage's (SARSA runs longer, 3.3.2)."""
    interface: Literal["keyboard", "gesture", "gamepad"] = "keyboard"
    """How the participant gives feedback or operates: keys, hand gestures (through a recogniser
    with its errors and latency), or a gamepad (teleoperation)."""
    hold: Literal["once", "repeat"] = "once"
    """A held key counts once per press (``once``) or gives its feedback at every control step
    while held (``repeat``)."""
    advised_episodes: Annotated[Count, Gt(0), Le(MAX_EPISODES)] | None = None
    """The participant advises in the first this many episodes of each run, and not after (the
    thesis's SeqCOACH+PS: 50 roll-outs, 4.4.1; the arm: 5 episodes, 4.4.2); None: in all."""
    keys: Literal["simultaneous", "select-dimension"] = "simultaneous"
    """Each action dimension has its own +/- keys, usable together, or (``select-dimension``,
    the 3-D dribbling interface of 3.3.3) number keys choose a dimension and two keys give
    increase or decrease."""

    @property
    def kind(self) -> LearnerKind:
        return LEARNERS[self.learner]

    @property
    def autonomous(self) -> bool:
        """No participant takes part: the runs are the study's, not each participant's."""
        return self.kind.signal is None

    def credit_delay(self, person: bool = False) -> str:
        """The credit assigner's delay density: the params' ``credit``, else the paired teacher's
        delay, which for a live participant (``person``) is a person's (TAMER's density), and so
        is it for a teacher drawn from a population or a profile: the learner cannot know each
        person's delay."""
        named = getattr(self.params, "credit", "teacher")
        if named != "teacher":
            return named
        teacher = getattr(self, "teacher", None)
        if person or (teacher is not None and (teacher.population or teacher.profile)):
            return PERSON_DELAY
        return self.teacher.delay if hasattr(self, "teacher") else "none"

    @model_validator(mode="after")
    def _interface_fits(self) -> ConditionBase:
        signal = self.kind.signal
        if self.interface == "gesture" and signal not in ("correction", "evaluation"):
            raise ValueError(f"gestures carry corrections or evaluations, not {self.learner}; "
                             "use the keyboard or a gamepad")
        if self.interface == "gamepad" and signal != "operation":
            raise ValueError(f"a gamepad operates the task (teleoperation), it does not teach {self.learner}")
        if self.advised_episodes is not None and signal not in ("correction", "evaluation"):
            raise ValueError(f"advised_episodes: no participant advises {self.learner}")
        if self.kind.advice_ends and self.advised_episodes is None:
            raise ValueError(f"{self.learner} needs advised_episodes, the episodes in which the participant advises "
                             "before policy search takes over (the thesis: 50)")
        return self


def _condition_model(name: str, kind: LearnerKind) -> type[ConditionBase]:
    fields: dict[str, Any] = {
        "learner": (Literal[name], Field(description="The learning algorithm.")),
        "params": (kind.params, Field(description="The learner's parameters; the task's values (Table 3.1) "
                                      "for what is left out.")),
    }
    if kind.signal in ("correction", "evaluation"):
        fields["teacher"] = (TeacherModel, Field(TeacherModel(), description="The simulated teacher: "
                                                 "[participants.teacher] plus overrides."))
    if kind.signal == "operation":
        fields["operator"] = (OperatorModel, Field(OperatorModel(), description="The simulated teleoperator: "
                                                   "[participants.operator] plus overrides."))
    if kind.signal is None:
        fields["runs"] = (Annotated[Count, Gt(0), Le(MAX_RUNS)], Field(description="Independent runs of the autonomous learner."))
    return create_model(f"{name.title().replace('-', '')}Condition", __base__=ConditionBase, **fields)


CONDITIONS = {name: _condition_model(name, kind) for name, kind in LEARNERS.items()}
# Each condition's model is a name of this module, as a class written here would be, so that a
# protocol pickles: a distributed simulation sends it to its workers (study.running.distributed).
assert not set(globals()) & {model.__name__ for model in CONDITIONS.values()}
globals().update({model.__name__: model for model in CONDITIONS.values()})
Condition = Annotated[Union[tuple(CONDITIONS.values())], Field(discriminator="learner")]  # noqa: UP007


class Stage(Strict):
    kind: Literal["instructions", "demo", "demonstration", "practice", "teaching", "evaluation", "break"]
    """Practice and teaching stages run episodes; a demonstration stage, before them, has each
    participant demonstrate the task ``episodes`` times (drawing a symbol, 5.5.1), the same
    demonstrations in every condition, and each condition's learner starts from them; an
    evaluation stage runs each final policy of the teaching stage before it, frozen and
    unadvised, from the task's evaluation scenarios in turn (Figure 3.7); the others are screens
    for live sessions."""
    runs: Annotated[Count, Gt(0), Le(MAX_RUNS)] = 1
    """Independent learning runs (each from scratch) per participant and condition; an evaluation
    stage has one per run of the teaching stage it evaluates."""
    episodes: Annotated[Count, Gt(0), Le(MAX_EPISODES)] | None = None
    """Episodes per run; required for practice, teaching and evaluation, and the demonstrations
    per participant for a demonstration stage."""
    text: str = ""
    """Screen text of an instructions or break stage."""
    seconds: Annotated[Number, Gt(0), Le(MAX_SECONDS)] = 60.0
    """How long the demo shows the oracle performing the task."""
    symbol: str | None = None
    """The symbol a demonstration stage of a writing task demonstrates, when it is not the one
    the task writes: policy reuse (5.10-5.12), a "z" demonstrated and then corrected into a "2"."""

    @model_validator(mode="after")
    def _episodes_where_learning(self) -> Stage:
        if self.kind in ("demonstration", "practice", "teaching", "evaluation") and self.episodes is None:
            raise ValueError(f"a {self.kind} stage needs 'episodes', the number of episodes per run")
        if self.symbol is not None and self.kind != "demonstration":
            raise ValueError(f"a {self.kind} stage demonstrates nothing; 'symbol' is a demonstration stage's")
        return self


class Order(Strict):
    scheme: Literal["latin-square", "fixed"] = "latin-square"
    """latin-square: a Williams design, balanced for first-order carry-over; fixed: as listed."""


class Participants(Strict):
    simulated: Annotated[Count, Gt(0), Le(MAX_PARTICIPANTS)]
    """How many simulated participants take part."""
    teacher: TeacherModel = TeacherModel()
    """Their teacher model (each condition may override parts of it), or the population or
    profile file each participant's is drawn from (:mod:`study.protocol.populations`)."""
    operator: OperatorModel = OperatorModel()
    """Their model as teleoperators (each teleoperation condition may override parts of it), or
    the population or profile file each participant's is drawn from."""
    gesture: GestureModel = GestureModel()
    """The simulated hand-gesture recogniser of conditions with ``interface = "gesture"``."""
    demonstrator: DemonstratorParams = DemonstratorParams()
    """How their demonstrations differ from the task's reference, in a demonstration stage."""


#: The default of ``[record] snapshot_every``. Continuous SARSA's 77,175 weights take about 0.4 MB
#: a snapshot; kept at every episode they made the bicycle's study file 6.2 GB, kept at every 10th
#: it is about 0.58 GB (README, "The study file"). In exchange a resume after a kill simulates
#: again at most 9 episodes of each unfinished run; a regrouped batch simulates nothing again
#: (:func:`study.running.simulate.run_group`).
SNAPSHOT_EVERY = 10


class Record(Strict):
    trace_stride: Annotated[Count, Ge(0), Le(MAX_STEPS)] = 1
    """Keep every n-th step in the step traces; 0 keeps none."""
    snapshot_every: Annotated[Count, Ge(1), Le(MAX_EPISODES)] = SNAPSHOT_EVERY
    """Keep the state of a simulated run (its learner's, its participant's and its generator's)
    at every n-th episode and at its last, where final policies are read; a resume continues
    each run from its last kept state and re-simulates the episodes after it, checking each
    against its record. Live sessions keep every episode's: a person's episodes cannot be
    re-simulated."""


class Claim(Strict):
    text: str
    """The thesis's words."""
    metric: str
    """What the claim measures: a name of the reports' claim metrics (:data:`reports.claims.METRICS`,
    each with what it measures and the fields it needs)."""
    condition: Slug
    reference: Slug | None = None
    threshold: Number | None = None
    episodes: Annotated[Count, Gt(0), Le(MAX_EPISODES)] | None = None
    measure: str | None = None
    """For metric_ratio: a measure the task records in evaluation episodes (dribbling_time …)."""
    thesis_value: Number | None = None
    """The thesis's number for this metric, where it gives one."""
    direction: Literal["higher", "lower"] | None = None
    """For comparisons without a number: whether the thesis puts the condition above or below the reference."""
    about: Literal["agents", "people"] = "agents"
    """What the claim is about: the agents (judged on any study), or the people themselves, their
    own teaching or operating (judged on live sessions only)."""

    @model_validator(mode="after")
    def _known_metric(self, info: ValidationInfo) -> Claim:
        """The reports own the claim metrics: whoever validates a protocol for them gives them as
        ``context={"claim_metrics": ...}``, a mapping of names to what has ``needs``."""
        metrics = (info.context or {}).get("claim_metrics")
        if metrics is None:
            return self
        if self.metric not in metrics:
            close = difflib.get_close_matches(self.metric, list(metrics), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ValueError(f"metric {self.metric!r} is not a claim metric{hint}; valid metrics are {', '.join(metrics)}")
        missing = [name for name in metrics[self.metric].needs if getattr(self, name) is None]
        if missing:
            raise ValueError(f"a {self.metric} claim needs {', '.join(missing)}")
        return self


class Power(Strict):
    """A power analysis (``study power``): how often a paired t-test on N participants finds the
    difference between two participant conditions, estimated from subsets of a pool of simulated
    participants who all did both."""

    condition: Slug
    """The condition whose difference to the reference is the effect (e.g. coach)."""
    reference: Slug
    """The condition it is compared with, by the same participants (e.g. teleoperation). A
    teleoperation condition counts each participant's best try, any other the mean over their runs."""
    participants: Annotated[list[Annotated[Count, Ge(2), Le(MAX_PARTICIPANTS)]], MinLen(1), MaxLen(MAX_ITEMS)] = [5, 10, 15, 20]
    """The numbers of participants N to try, increasing (a paired t-test needs at least 2)."""
    alpha: Annotated[Number, Gt(0), Lt(1)] = 0.05
    """Significance level of the two-sided tests."""
    target: Annotated[Number, Gt(0), Lt(1)] = 0.8
    """The power sought: the smallest N that reaches it is reported."""
    pool: Annotated[Count, Gt(0), Le(MAX_PARTICIPANTS)] | None = None
    """Simulated participants the subsets are drawn from: 4 × the largest N when left out, and at
    least 2 × it (subsets of fewer share most of their participants, and say little beyond the pool)."""
    subsets: Annotated[Count, Ge(100), Le(MAX_SUBSETS)] = 2000
    """Subsets of N participants drawn, without replacement, for each N: the Monte Carlo standard
    error of a power p is sqrt(p (1 - p) / subsets), at most 0.011 with 2,000."""

    @property
    def pool_size(self) -> int:
        """The number of simulated participants in the pool."""
        return self.pool or 4 * max(self.participants)

    @field_validator("participants")
    @classmethod
    def _increasing(cls, participants: list[int]) -> list[int]:
        if any(b <= a for a, b in zip(participants, participants[1:])):
            raise ValueError(f"the numbers of participants must increase, got {participants}")
        return participants

    @model_validator(mode="after")
    def _pool_fits(self) -> Power:
        largest = max(self.participants)
        if self.pool is None and self.pool_size > MAX_PARTICIPANTS:
            raise ValueError(f"the default pool, 4 × {largest} = {self.pool_size:,} simulated participants, exceeds "
                             f"{MAX_PARTICIPANTS:,}; give 'pool', from {2 * largest} to {MAX_PARTICIPANTS:,}")
        if self.pool_size < 2 * largest:
            raise ValueError(f"pool = {self.pool_size} must be at least twice the largest number of participants "
                             f"({largest})")
        return self


class Analysis(Strict):
    stage: Literal["practice", "teaching"] = "teaching"
    """Which stage's runs make the learning curves (3.3: practice is not used)."""
    criterion: Annotated[Number, Gt(0), Le(1)] = 0.95
    """Episodes to criterion: the first episode at this fraction of the final return (3.3.5)."""
    final_window: Annotated[Count, Gt(0), Le(MAX_EPISODES)] = 5
    """The final return is the mean of this many last episodes."""
    value: Literal["return", "reward_per_step"] = "return"
    """What the curves show per episode: its return, or its average reward per step."""
    baseline: Number = 0.0
    """Value of an agent that learned nothing; the criterion is baseline + criterion × (final - baseline)."""
    reference: Slug | None = None
    """Condition the relative-difference figure (3.13) compares against."""
    scale: Annotated[Number, Gt(0)] | None = None
    """Normaliser of that difference: the best possible return (5,000 for Cart-Pole)."""
    claims: Annotated[list[Claim], MaxLen(MAX_ITEMS)] = []
    power: Power | None = None
    """The power analysis of ``study power``, when the protocol asks for one."""


class Protocol(Strict):
    study: StudyInfo
    task: TaskSpec
    features: FeatureSpec | None = None
    conditions: Annotated[list[Condition], MinLen(1), MaxLen(MAX_ITEMS)]
    stages: Annotated[list[Stage], MinLen(1), MaxLen(MAX_ITEMS)]
    order: Order = Order()
    participants: Participants
    record: Record = Record()
    analysis: Analysis = Analysis()

    @model_validator(mode="before")
    @classmethod
    def _fill_defaults(cls, data: Any) -> Any:
        """The task's rows fill a condition's missing parameters; the shared teacher its teacher's."""
        if not isinstance(data, dict) or not isinstance(data.get("conditions"), list):
            return data
        task = table(data, "task").get("name")
        for i, condition in enumerate(data["conditions"]):
            kind = LEARNERS.get(condition.get("learner")) if isinstance(condition, dict) else None
            if task in TASKS and kind is not None and kind.tasks is not None and task not in kind.tasks:
                learner = condition["learner"]
                raise ValueError(f"conditions[{i}] ({learner} on {task}): {learner} runs on {', '.join(kind.tasks)} only")
        rows = task_class(task).defaults.params if task in TASKS else {}
        participants = table(data, "participants")
        models = {"teacher": table(participants, "teacher"), "operator": table(participants, "operator")}
        return {**data, "conditions": [_inherit(c, rows, models) for c in data["conditions"]]}

    @field_validator("conditions")
    @classmethod
    def _unique_ids(cls, conditions: list[Condition]) -> list[Condition]:
        ids = [c.id for c in conditions]
        if len(set(ids)) != len(ids):
            raise ValueError(f"condition ids must be unique, got {ids}")
        return conditions

    @model_validator(mode="after")
    def _consistent(self) -> Protocol:
        if not any(s.kind in ("practice", "teaching") for s in self.stages):
            raise ValueError("the stages need at least one practice or teaching stage")
        for i, stage in enumerate(self.stages):
            if stage.kind == "evaluation" and self.evaluated_stage(i) is None:
                raise ValueError(f"stages[{i}] evaluates the teaching stage before it, and there is none")
            if stage.kind == "evaluation" and not hasattr(task_class(self.task.name), "scenario_states"):
                raise ValueError(f"stages[{i}]: {self.task.name} has no evaluation scenarios")
        self._check_demonstrations()
        if any(c.autonomous for c in self.conditions) and not any(s.kind == self.analysis.stage for s in self.stages):
            raise ValueError(f"autonomous learners run in the analysed stage, and there is no {self.analysis.stage} stage")
        task = make_task(self.task.name)
        if self.features is not None and len(self.features.centres) != task.obs_dim:
            raise ValueError(f"[features] gives centres for {len(self.features.centres)} dimensions; "
                             f"{self.task.name} observes {task.obs_dim}")
        for i, condition in enumerate(self.conditions):
            _check_task_fits(i, condition, task, self.features is not None)
            _check_teacher_policy(i, condition, self.conditions[:i])
            _check_anticipation(i, condition, task)
        ids = [c.id for c in self.conditions]
        power = self.analysis.power
        named = [("analysis.reference", self.analysis.reference)]
        named += [(f"analysis.power.{key}", getattr(power, key)) for key in ("condition", "reference") if power]
        named += [(f"analysis.claims[{i}].{key}", getattr(claim, key))
                  for i, claim in enumerate(self.analysis.claims) for key in ("condition", "reference")]
        for key, name in named:
            if name is not None and name not in ids:
                hint = difflib.get_close_matches(name, ids, n=1)
                raise ValueError(f"{key}: {name!r} is not a condition{f' (did you mean {hint[0]!r}?)' if hint else ''}; "
                                 f"the conditions are {', '.join(ids)}")
        runs, _ = self.planned()
        if runs > MAX_PLANNED_RUNS:
            raise ValueError(f"the plan has {runs:,} runs; a study may plan at most {MAX_PLANNED_RUNS:,} "
                             "(fewer participants, stages, runs or conditions)")
        if power is not None:
            self._check_power(power)
        return self

    def _check_demonstrations(self) -> None:
        """A demonstration stage: one, before the learning stages, on a task with a path to copy,
        for learners that start from demonstrations."""
        stages = [i for i, s in enumerate(self.stages) if s.kind == "demonstration"]
        demonstrated = [i for i, c in enumerate(self.conditions) if c.kind.signal == "demonstration"]
        if (stages or demonstrated) and not hasattr(task_class(self.task.name), "reference"):
            where = f"stages[{stages[0]}]" if stages else f"conditions[{demonstrated[0]}]"
            raise ValueError(f"{where}: {self.task.name} has no path a participant can demonstrate "
                             "(the writing tasks and ball in a cup have)")
        if not stages:
            return
        if len(stages) > 1:
            raise ValueError(f"stages{stages}: a protocol has at most one demonstration stage")
        if self.stages[stages[0]].symbol is not None:
            self.demonstrated_task()  # a writing task, and a symbol it has
        if self.stages[stages[0]].runs != 1:
            raise ValueError(f"stages[{stages[0]}]: a demonstration stage has one run, the participant's one set "
                             "of demonstrations")
        if any(i < stages[0] for i, _ in self.learning_stages):
            raise ValueError(f"stages[{stages[0]}]: the demonstration stage comes before every practice and teaching stage")
        for i, condition in enumerate(self.conditions):
            if not condition.kind.imitates:
                able = ", ".join(name for name, kind in LEARNERS.items() if kind.imitates)
                raise ValueError(f"conditions[{i}] ({condition.learner}): {condition.learner} cannot start from "
                                 f"demonstrations; a demonstration stage needs learners that can ({able})")
        if all(condition.autonomous for condition in self.conditions):
            raise ValueError(f"stages[{stages[0]}]: a demonstration stage needs a condition with participants, "
                             "who give the demonstrations")

    def demonstrated_task(self) -> Task:
        """The task as the demonstration stage demonstrates it: writing the stage's symbol, if it names one."""
        stage = self.demonstration_stage
        symbol = None if stage is None else self.stages[stage].symbol
        if symbol is None:
            return self.task.make()
        return TaskSpec(**{**self.task.model_dump(), "symbol": symbol}).make()

    @property
    def demonstration_stage(self) -> int | None:
        """The index of the demonstration stage, if there is one."""
        return next((i for i, s in enumerate(self.stages) if s.kind == "demonstration"), None)

    def _check_power(self, power: Power) -> None:
        """The two conditions of the power analysis have participants, and its plan is not too large."""
        if power.condition == power.reference:
            raise ValueError(f"analysis.power: condition and reference are both {power.condition!r}; "
                             "the effect is the difference between two conditions")
        for key in ("condition", "reference"):
            condition = self.condition(getattr(power, key))
            if condition.autonomous:
                raise ValueError(f"analysis.power.{key}: {condition.id!r} is autonomous (no participant takes part); "
                                 "a paired comparison needs two conditions with participants")
        runs, _ = self.planned(power.pool_size, only=(power.condition, power.reference))
        if runs > MAX_PLANNED_RUNS:
            raise ValueError(f"analysis.power: its pool of {power.pool_size:,} participants plans {runs:,} runs; "
                             f"a study may plan at most {MAX_PLANNED_RUNS:,} (a smaller pool, fewer stages or runs)")

    def condition(self, condition_id: str) -> ConditionBase:
        """The condition with this id."""
        return next(c for c in self.conditions if c.id == condition_id)

    @property
    def learning_stages(self) -> list[tuple[int, Stage]]:
        """(index, stage) of the stages where a learner learns."""
        return [(i, s) for i, s in enumerate(self.stages) if s.kind in ("practice", "teaching")]

    @property
    def analysed_stage(self) -> int:
        """The index of the first stage of the analysed kind: where autonomous learners run."""
        return next(i for i, s in self.learning_stages if s.kind == self.analysis.stage)

    def condition_stages(self, condition: ConditionBase) -> list[tuple[int, int, int, int | None]]:
        """Where a participant runs a condition, in that order: (stage index, runs, episodes per
        run, the index of the teaching stage it evaluates or None), the demonstration stage first,
        then the learning stages, then the evaluations."""
        shown = self.demonstration_stage
        stages = [] if shown is None else [(shown, self.stages[shown].runs, self.stages[shown].episodes, None)]
        stages += [(s, stage.runs, condition.episodes or stage.episodes, None) for s, stage in self.learning_stages]
        if condition.kind.signal != "operation":  # a person operating has no policy to freeze and evaluate
            for e, stage in enumerate(self.stages):
                if stage.kind == "evaluation":
                    taught = self.evaluated_stage(e)
                    stages.append((e, self.stages[taught].runs, stage.episodes, taught))
        return stages

    def planned(self, participants: int | None = None, only: Collection[str] | None = None) -> tuple[int, int]:
        """How many runs and episodes the plan has (:func:`study.protocol.plan.build_plan`), or its
        conditions ``only``, counted without listing them."""
        count = participants or self.participants.simulated
        runs = episodes = 0
        for condition in self.conditions:
            if only is not None and condition.id not in only:
                continue
            if condition.autonomous:
                per_run = condition.episodes or self.stages[self.analysed_stage].episodes
                runs, episodes = runs + condition.runs, episodes + condition.runs * per_run
                continue
            for _, stage_runs, per_run, _ in self.condition_stages(condition):
                runs, episodes = runs + count * stage_runs, episodes + count * stage_runs * per_run
        return runs, episodes

    def evaluated_stage(self, index: int) -> int | None:
        """The index of the teaching stage an evaluation stage evaluates: the last one before it."""
        return next((i for i in range(index - 1, -1, -1) if self.stages[i].kind == "teaching"), None)


def table(data: dict, key: str) -> dict:
    """The table at ``key`` of raw protocol data, or {} where there is none (or it is no table)."""
    value = data.get(key, {})
    return value if isinstance(value, dict) else {}


def _check_task_fits(index: int, condition: ConditionBase, task: Task, own_features: bool) -> None:
    """The task has what the condition's learner needs from it (a feature map or boxes), and a
    value per action dimension has one for each of the task's (or of what the learner acts on)."""
    kind, where = condition.kind, f"conditions[{index}] ({condition.learner} on {task.name})"
    for name, value in vars(condition.params).items():
        dims = correction_dims(kind, task) if name == "e" else kind.action_dims(task)
        what = "correction channel" if name == "e" and corrects_in_task_space(task) else "action dimension"
        if isinstance(value, tuple) and len(value) != dims:
            raise ValueError(f"conditions[{index}].params.{name}: {len(value)} values for {dims} {what}"
                             f"{'s' * (dims > 1)}; give one per {what.split()[-1]}")
    if kind.features == "features" and not own_features and task.defaults.features is None:
        raise ValueError(f"{where}: {condition.learner} needs a feature map, and {task.name} has no default "
                         "one; give the protocol a [features] table")
    if kind.features == "boxes" and task.defaults.boxes is None:
        raise ValueError(f"{where}: {condition.learner} needs the task's boxes, and {task.name} has none")


def _check_teacher_policy(index: int, condition: ConditionBase, earlier: list[ConditionBase]) -> None:
    """A teacher that follows a learned policy names a policy-search condition listed before its own."""
    policy = getattr(getattr(condition, "teacher", None), "policy", None)
    if policy is None:
        return
    learners = [c.id for c in earlier if c.kind.linear_policy]
    if policy not in learners:
        listed = f"the earlier ones are {', '.join(learners)}" if learners else "there is none before it"
        raise ValueError(f"conditions[{index}].teacher.policy: {policy!r} is not a policy-search condition listed "
                         f"before this one (cem, pibb or pibb-cma); {listed}")


def _check_anticipation(index: int, condition: ConditionBase, task: Task) -> None:
    """An anticipating teacher predicts through the task's internal model: the task needs one."""
    teacher = getattr(condition, "teacher", None)
    if teacher is not None and teacher.anticipation_s > 0 and internal_model(task) is None:
        raise ValueError(f"conditions[{index}].teacher.anticipation_s: {task.name} has no internal model to predict "
                         "with; an anticipating teacher needs one (anticipation_s = 0 judges the state seen)")


def _inherit(condition: Any, rows: dict, models: dict[str, dict]) -> Any:
    """A condition with the defaults under what it writes itself (a malformed one is left alone)."""
    if not isinstance(condition, dict) or condition.get("learner") not in LEARNERS:
        return condition
    kind = LEARNERS[condition["learner"]]
    out = dict(condition)
    defaults = [("params", kind.task_params(rows))]
    defaults += [("teacher", models["teacher"])] if kind.signal in ("correction", "evaluation") else []
    defaults += [("operator", models["operator"])] if kind.signal == "operation" else []
    for key, values in defaults:
        own = out.get(key, {})
        if isinstance(own, dict):
            if "population" in own or "profile" in own:  # the condition's file replaces the shared one
                values = {k: v for k, v in values.items() if k not in ("population", "profile")}
            out[key] = {**values, **own}
    return out
