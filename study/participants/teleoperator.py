"""The simulated teleoperator: a stand-in for a participant who operates the task with keys.

In a teleoperation condition nothing learns: the participant holds the task's operation keys
(:class:`tasks.base.OperationKey`) and the keys set the action. The thesis compares the
participants' own progress as operators with the agents they teach (3.3.1, 3.3.2, 3.3.4, T4.2).
This module simulates such an operator for automated builds.

The model, per control step t of one run
----------------------------------------
1. **Perception, late and noisy.** The operator sees the observation of d_t steps ago, d_t drawn
   from a named delay density in wall-clock seconds (:mod:`study.credit`), so at a speed factor
   of 5 its reaction spans five times as many steps. Each perceived quantity is off by a
   relative Gaussian error, s̃ = s_{t-d}·(1 + σ_k z) (Weber's law: what a person can tell apart
   grows in proportion to the magnitude).
2. **Prediction.** With an internal model of the task (``forward``), the operator predicts the
   present from what it saw and the keys it has held since, s̃_t = f(… f(s̃_{t-d}, a_{t-d}) …,
   a_{t-1}): a Smith predictor, the classic account of how people act through their own delay
   (Miall, Weir, Wolpert & Stein 1993, "Is the cerebellum a Smith predictor?", J. Motor
   Behavior 25(3)). The model carries the perception error forward, and through an unstable
   task (the pole) the error grows with the prediction's horizon in simulated time, five times
   longer at 5×. The model itself is wrong too: each predicted quantity is off by a further
   relative Gaussian error, s̃_t ← s̃_t·(1 + μ_k √n z), n = d_t the steps predicted (as if each
   step of the model erred independently, a random walk). Without ``forward`` the operator acts
   on what it saw, and the model error does nothing.
3. **Intention.** u = P_T(s̃_t), the task's oracle.
4. **Keys.** Per action dimension, the operator holds the key of that dimension whose value v is
   nearest u, provided u/v > ``deadband`` (u reaches past that fraction of the key's value, on
   its side of 0); otherwise no key. With the default 0.5 the operator picks whichever of "no
   key" (value 0) and the keys is nearest its intention. The dimension's action is the held
   key's value, or 0.
5. **Slips.** With probability p_k per step and dimension, the operator holds another choice
   than it meant (a wrong key, no key, or a key when it meant none), uniformly among the others.
6. Until its first perception of the episode arrives (d_t > t), it holds no key.

**Practice** (the power law of practice, Newell & Rosenbloom 1981): in the operator's k-th
episode of the condition, counting the ``experience`` it brings from earlier stages,

    σ_k = σ_0 · (1 + k)^(-rate),    p_k = p_0 · (1 + k)^(-rate),    μ_k = μ_0 · (1 + k)^(-rate).

Each run may have its own model (participants drawn from a population,
:mod:`study.participants.population`); a run then operates as a batch of one with its model.

Sourced and assumed values
--------------------------
- delay ``"tamer-uniform"``, U(0.2, 0.6) s: TAMER's density for human feedback (Knox & Stone
  2009, see :mod:`study.credit`); its lower end is a typical simple visual reaction time. That
  an operator's perception lags as a trainer's reaction does is an assumption.
- the Smith predictor through the task's own dynamics: the mechanism is sourced (Miall et al.
  1993). With μ_0 = 0, the default, the model is exact and all error comes from perception.
- the model error μ_0 (``model_error``, default 0, the exact model; the human-like operators'
  1.25 is calibrated on Figure 3.5a's teleoperation curve, protocols/profiles/human-like/
  operators.toml): that people's predictions worsen the further ahead they predict, and
  improve with experience of the process, is sourced (Rouse 1975, "Models of man as a
  suboptimal predictor", NASA N75-19161: people predict a dynamic system's future states worse
  the further ahead they predict and the less experience they have of the process); Wolpert,
  Ghahramani & Jordan ("Forward dynamic models in human motor control: psychophysical
  evidence", NIPS 7, 1995) study how errors propagate in time through people's
  forward models (that the estimate's error grows over the first second of a movement is
  ⚠ from memory). That people learn a model of an unknown plant with practice is sourced too:
  over 40 trials the feedforward of people controlling an unknown system came to approximate
  its inverse, while their feedback and delay did not change (Zhang et al., "The roles of
  feedback and feedforward as humans learn to control unknown dynamic systems", IEEE Trans.
  Cybernetics 48(2), 2018; ⚠ authors from memory).
  The form is an assumption: relative (as perception is), independent per predicted step (so
  its sd grows as √n), drawn once per control step, and reduced by practice at the same rate
  as the other errors. n counts the task's steps, not seconds: a task with a shorter dt errs
  more over the same simulated time.
- σ_0 = 1.0 and p_0 = 0.05: assumptions, calibrated. Discrimination thresholds for visual
  speed are ~5-10 % (⚠ from memory, not confirmed); σ_0 is far larger because it stands for every
  misjudgment of a novice. It was chosen so a novice Cart-Pole operator at 1× balances for about
  70 steps and, after 20 episodes, a few hundred (the order of the participants' best
  teleoperation in Table 4.2, -249 against -4576 for teaching); with σ_0 = 0.3 it balanced
  700 steps in its first episode and 4,600 in its fifth.
- rate 0.3: the power law's exponent for time per trial is often 0.2-0.3 (⚠ secondary sources);
  applying it to error rates is an assumption (Heathcote, Brown & Mewhort 2000 find an
  exponential fits single learners better).
- deadband 0.5 (the nearest choice): an assumption.

Measured with the defaults
--------------------------
Mean return of 50 runs in one episode, after 0 / 4 / 19 / 99 / 149 episodes of practice:

=================  ======================================  ==================================
task, speed        with ``forward``                        without
=================  ======================================  ==================================
Cart-Pole 1×       71 / 107 / 256 / 3,589 / 4,341          39 / 40 / 43 / 45 / 44
Cart-Pole 5×       35 / 37 / 37 / 39 / 39                  35 / 37 / 37 / 39 / 39
Mountain Car 1×    -171 / -144 / -116 / -99 / -98          -176 / -119 / -109 / -109 / -109
Mountain Car 5×    -205 / -175 / -159 / -155 / -154        -975 / -961 / -947 / -952 / -940
=================  ======================================  ==================================

With a model error, Cart-Pole 1× (24 runs, one episode, after 0 / 20 / 40 / 170 episodes):
59 / 203 / 495 / 4,379 steps at μ_0 = 0, 61 / 200 / 751 / 4,379 at 0.1, 44 / 115 / 177 / 2,877
at 0.4, 37 / 74 / 89 / 223 at 0.8 and 38 / 55 / 59 / 78 at 1.6. A relative error scales each
quantity the LQR oracle weighs, which its gain margin tolerates: small values change little.

Without prediction the LQR oracle keeps the pole up through no more than about 0.08 s of lag, so
a Cart-Pole operator never balances; at 5× the pole falls (about 40 steps, 0.16 s of wall-clock
time) before the first reaction arrives, with or without it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Annotated, Callable

import numpy as np
from annotated_types import Ge, Le, Lt
from pydantic.dataclasses import dataclass

from study.credit import Delay, History, delay_steps
from study.interfaces import PARAMETERS, Number
from study.participants.teachers import one_source, window_length
from tasks.base import OperationKey


@dataclass(frozen=True, config=PARAMETERS)
class OperatorModel:
    """How a simulated teleoperator behaves (see the module notes for sources)."""

    delay: Delay = "tamer-uniform"
    """Reaction delay density (a name from study.credit.DELAY_DENSITIES or a parametric spec)."""
    perception_noise: Annotated[Number, Ge(0)] = 1.0
    """σ_0: relative error of each perceived quantity in the first episode (Weber's law)."""
    slip_probability: Annotated[Number, Ge(0), Le(1)] = 0.05
    """p_0: chance per step and dimension of a wrong or missed key in the first episode."""
    practice_rate: Annotated[Number, Ge(0)] = 0.3
    """Exponent of the power law of practice: errors scale as (1 + episodes operated)^-rate."""
    deadband: Annotated[Number, Ge(0), Lt(1)] = 0.5
    """A key is held only when the intended action exceeds this fraction of its value."""
    model_error: Annotated[Number, Ge(0)] = 0.0
    """μ_0: relative error, per √step predicted, of the internal model's prediction of the present
    in the first episode; 0 predicts exactly (the module notes)."""
    population: str | None = None
    """A population file (relative to the protocol's folder) each simulated participant draws
    this model from once (:mod:`study.participants.population`); the fields written beside it
    apply to everyone."""
    profile: str | None = None
    """A profile file, one person's fitted model, every simulated participant's."""

    def __post_init__(self) -> None:
        one_source(self)


def practice_factor(episodes: np.ndarray | float, rate: float) -> np.ndarray:
    """How much of a novice's error is left after ``episodes`` of practice: (1 + episodes)^-rate."""
    return (1.0 + np.asarray(episodes, dtype=float)) ** -rate


def key_table(keys: tuple[OperationKey, ...], action_dim: int) -> tuple[np.ndarray, np.ndarray]:
    """The choices of each action dimension: no key (value 0) first, then its keys.

    Returns
    -------
    values : array, shape (D, C)
        ``values[d, 0] = 0``; unused places (dimensions with fewer keys) are NaN.
    counts : array of int, shape (D,)
        How many choices each dimension has, "no key" included.
    """
    per_dim = [[k.value for k in keys if k.dimension == d] for d in range(action_dim)]
    if any(k.dimension not in range(action_dim) for k in keys):
        raise ValueError(f"a key drives a dimension outside 0..{action_dim - 1}: {keys}")
    counts = np.array([1 + len(v) for v in per_dim])
    values = np.full((action_dim, counts.max()), np.nan)
    for d, v in enumerate(per_dim):
        values[d, : counts[d]] = [0.0, *v]
    return values, counts


def choose_keys(intent: np.ndarray, values: np.ndarray, deadband: float | np.ndarray) -> np.ndarray:
    """The choice each dimension holds for intended actions (B, D): an index into ``values``.

    The nearest key wins when the intention reaches past ``deadband`` (one for all, or each run's,
    shape (B, 1)) of its value; else 0 (no key).
    """
    keys = values[:, 1:]  # (D, C-1)
    if keys.shape[1] == 0:
        return np.zeros(intent.shape, dtype=int)
    gap = np.abs(intent[:, :, None] - keys[None])  # (B, D, C-1), NaN where no key
    nearest = np.nanargmin(np.where(np.isnan(gap), np.inf, gap), axis=2)
    value = np.take_along_axis(np.broadcast_to(keys, gap.shape), nearest[:, :, None], axis=2)[:, :, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        hold = intent / value > deadband
    return np.where(hold, nearest + 1, 0)


class SimulatedTeleoperator:
    """A batch of simulated teleoperators, one per run; kind ``operation``.

    Parameters
    ----------
    model : OperatorModel, or a sequence of ``n_runs`` of them
        One model for every run, or each run's own (participants drawn from a population).
    oracle : callable
        P_T, observations (B, n) -> intended actions (B, D).
    keys : tuple of OperationKey
        The task's ``operation_keys``.
    action_dim, obs_dim : int
    n_runs : int
    period : float
        Wall-clock seconds per control step.
    max_steps : int
        Longest episode, the size of each episode's block of random draws.
    experience : array, shape (B,)
        Episodes each run's operator has already operated this task in earlier stages.
    forward : callable, optional
        The operator's internal model, ``forward(obs (B, n), action (B, D)) -> next obs``; for a
        task whose observation is its state, ``lambda o, a: task.observe(task.step(o, a))``.
        Without it the operator acts on the delayed perception itself.

    Notes
    -----
    An episode's random block: ``max_steps`` rows of uniforms (delay, then per dimension slip
    and slip choice), then ``max_steps`` rows of ``obs_dim`` standard normals (perception), then,
    for a model error above 0 only, ``max_steps`` rows of ``obs_dim`` standard normals (the
    model's error): an exact model draws what it drew before the model could err.
    """

    kind = "operation"

    def __init__(self, model: OperatorModel | Sequence[OperatorModel], oracle: Callable[[np.ndarray], np.ndarray],
                 keys: tuple[OperationKey, ...], action_dim: int, obs_dim: int, n_runs: int, period: float,
                 max_steps: int, experience: np.ndarray,
                 forward: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None):
        self.models = [model] * n_runs if isinstance(model, OperatorModel) else list(model)
        if len(self.models) != n_runs:
            raise ValueError(f"{len(self.models)} operator models for {n_runs} runs")
        self.deadband = np.array([[m.deadband] for m in self.models])
        self.oracle = oracle
        self.forward = forward
        self.period = period
        self.max_steps = max_steps
        self.values, self.counts = key_table(tuple(keys), action_dim)
        self.experience = np.broadcast_to(np.asarray(experience, dtype=float), (n_runs,)).copy()
        window = max(window_length(m.delay, period) for m in self.models)
        self.seen = History(n_runs, window, obs=(obs_dim,), held=(action_dim,))
        self.delay = np.zeros((n_runs, max_steps), dtype=int)
        self.slip = np.zeros((n_runs, max_steps, action_dim), dtype=bool)
        self.slip_to = np.zeros((n_runs, max_steps, action_dim), dtype=int)
        self.noise = np.zeros((n_runs, max_steps, obs_dim))
        self.model_noise = np.zeros((n_runs, max_steps, obs_dim))
        self.skill = np.ones(n_runs)

    def start_episode(self, run: int, rng: np.random.Generator, episode: int) -> None:
        """Draw the run's delays, slips, perception errors and model errors for a whole episode."""
        m, dims = self.models[run], self.slip.shape[2]
        self.skill[run] = practice_factor(self.experience[run] + episode, m.practice_rate)
        u = rng.random((self.max_steps, 1 + 2 * dims))
        z = rng.standard_normal((self.max_steps, self.noise.shape[2]))
        self.delay[run] = delay_steps(m.delay, self.period, u[:, 0])
        self.slip[run] = u[:, 1 : 1 + dims] < m.slip_probability * self.skill[run]
        others = self.counts - 1  # the choices a slip can land on
        self.slip_to[run] = 1 + np.floor(u[:, 1 + dims :] * others).astype(int)  # an offset in 1..others
        self.noise[run] = m.perception_noise * self.skill[run] * z
        self.model_noise[run] = 0.0
        if m.model_error > 0:
            self.model_noise[run] = m.model_error * self.skill[run] * rng.standard_normal(z.shape)
        self.seen.start_episode(run)

    def feedback(self, obs: np.ndarray, action: np.ndarray) -> np.ndarray:
        """The action (B, D) the held keys set, for observations (B, n); ``action`` is unused."""
        self.seen.push(obs=obs)  # the keys held this step are set below, once chosen
        runs, t = np.arange(len(obs)), self.seen.steps - 1  # the step within the episode
        delay = self.delay[runs, t]
        perceived = self.seen.seen(delay)
        belief = self.seen.recall("obs", delay) * (1.0 + self.noise[runs, t])
        if self.forward is not None:
            belief = self._predict(belief, delay, perceived)
            belief = belief * (1.0 + np.sqrt(delay)[:, None] * self.model_noise[runs, t])
        choice = choose_keys(self.oracle(belief), self.values, self.deadband)
        choice = np.where(perceived[:, None], choice, 0)
        slipped = (choice + self.slip_to[runs, t]) % self.counts
        choice = np.where(self.slip[runs, t], slipped, choice)
        act = np.take_along_axis(np.broadcast_to(self.values, (len(obs), *self.values.shape)),
                                 choice[:, :, None], axis=2)[:, :, 0]
        self.seen.set_latest("held", act)
        return act

    def _predict(self, belief: np.ndarray, delay: np.ndarray, perceived: np.ndarray) -> np.ndarray:
        """Roll the perceived state forward through the keys held since, to the present."""
        steps = int(delay.max(initial=0))
        # The keys held k = 0 … steps-1 steps after the perceived one, at once: (steps, B, D).
        held = self.seen.recall("held", np.maximum(delay[:, None] - np.arange(steps), 0)).transpose(1, 0, 2).copy()
        for k in range(steps):
            rolling = (k < delay) & perceived
            if not rolling.any():
                break
            belief = np.where(rolling[:, None], self.forward(belief, held[k]), belief)
        return belief

    def end_episode(self, run: int, episode_return: float) -> None:
        """Nothing to update: practice counts episodes, not their returns."""

    def snapshot(self, run: int) -> dict[str, np.ndarray]:
        """Nothing beyond the episode count, which the runner restores: an empty snapshot."""
        return {}

    def restore(self, run: int, snapshot: dict[str, np.ndarray]) -> None:
        """Nothing to restore (see :meth:`snapshot`)."""
