"""Simulated participants who judge the agent's actions: the thesis's teacher model, batched.

The teacher knows a good policy P_T: the task's oracle, or a policy learned before the teacher
teaches (chapter 4's P_pt, :mod:`study.running.teacher_policy`). The corrective teacher of COACH
(:class:`CorrectiveTeacher`) corrects the agent toward it,

    h = sign(P_T(s) - P(s))   with probability ε, else 0                        (3.18), (4.7)
    h ← -h                     with probability η                                (4.8)

and the evaluative teacher of TAMER and ACTAMER (:class:`EvaluativeTeacher`) says "good" or
"bad" of the same action, with the same ε, η and timing.

ε starts at 0.5 and is multiplied by 0.95 after every episode (3.3.5, 4.4.1): the teacher's
attention fades. Beyond the thesis's model, the teacher can react late, alternate no faster than
a person can, stop once satisfied, anticipate, give bursts and tire:

- **delay**: the feedback given now is about the state-action pair d steps ago, d drawn from a
  named delay density (:mod:`study.credit`) in wall-clock seconds, so at a speed factor of 5 the
  same reaction covers five times as many steps. ``"none"`` is the thesis's teacher.
- **alternation cap**: feedback opposite to the last one on the same channel (an action
  dimension, or good/bad) is dropped unless ``min_alternation_s`` has passed. Pressing two keys
  in turn as fast as possible takes a person about 0.15-0.2 s per press (maximal tapping rates of
  5-7 Hz), so 0.15 s is a human-like setting; 0 switches the cap off.
- **rate cap**: feedback of either sign on a channel is dropped unless ``min_interval_s`` has
  passed since the channel's last one: a person taps one key at most 5-7 times a second, while
  the thesis's teacher (3.3.5) may correct every step, 50 times a second at 1× and 250 at 5×.
  0 (the default) keeps the thesis's teacher.
- **satisfaction**: after ``satisfied_episodes`` consecutive episodes with a return of at least
  ``satisfied_return``, the teacher stops advising for the rest of the run (3.3.4).
- **anticipation**: a person corrects a fall before it happens. With ``anticipation_s`` > 0 the
  teacher judges the state it predicts that far ahead of the (delayed) state it saw: it rolls the
  task's internal model (:func:`tasks.base.internal_model`) round(anticipation_s / period) steps
  from that observation, holding the action it judges, and compares the oracle's action at the
  predicted state with that action, h = sign(P_T(ŝ) - a). The teacher's interface sees the
  actions taken, never the agent's policy, so holding the judged action is the prediction it can
  make; it also asks the question a person asks: "if the cart keeps pushing like this, where
  does the pole go, and what should it do about it now?". The prediction is off by Gaussian
  noise of standard deviation ``prediction_spread``·√steps on every observation dimension, a
  random walk's growth with the horizon. Both are assumptions: that people anticipate the
  balancing tasks is the thesis's account of why they can teach them with their delay, the
  model and its spread are ours. 0 (the default) judges the state seen, the thesis's teacher.
  The evaluative and effector teachers anticipate the same way: they judge the predicted state.

  Measured: see "What teaches with a person's delay" below.
- **noticeable error**: a person corrects what they can see is wrong, not every difference from
  the oracle. With ``noticeable_error`` > 0 the corrective teacher says nothing where the action
  is within that fraction of the action range of P_T's, |P_T(s)_d - a_d| <= noticeable_error·
  (high_d - low_d). 0.25 is the evaluative teacher's resolution (see below), so both teachers
  then judge at the same grain. The size is an assumption; that people do not correct errors
  below what they perceive is the notion of a perception threshold. 0 (the default) is the
  thesis's teacher, which corrects every difference. Only teachers of actions have it: the
  evaluative teacher has its own tolerance, and a teacher watching an effector refuses it.
- **move and wait**: under a transmission delay, operators move, then wait until they see the
  effect before moving again (Ferrell, "Remote manipulation with transmission delay", IEEE
  Trans. Human Factors in Electronics 6(1), 1965). With ``wait_for_effect`` the teacher gives
  no feedback on a channel about a state it saw before its last feedback on that channel: its
  next correction judges a state that already shows the last one's effect. Off by default.

What teaches with a person's delay
----------------------------------
Measured on protocols/example-delayed-teacher.toml (COACH on Cart-Pole, Figure 3.5a's settings,
TAMER's U(0.2, 0.6) s delay, 10 participants × 2 runs, 60 episodes; the mean curve's last five
episodes, optimum 5,000 steps; the protocol's header and the README give the table from records).
A reactive teacher with the delay learns, then loses it (it ends near 130 steps); anticipation,
as modelled above, does not help: holding the judged action 0.4 s ahead ends lower still, and
predicting under the agent's own policy (a variant tried and not kept, as it needs the learner's
policy) was no better than not anticipating. What teaches is the noticeable error with move and
wait: without them the delayed corrections of small errors near balance drive the policy off
(every difference is corrected, 0.2-0.6 s late, over and over before its effect shows).

- **bursts**: people often press a key several times in a row, where one press of a judgement
  would do. After a feedback on a channel, the first press the rate cap allows repeats the same
  key with probability ``burst_probability`` instead of a fresh judgement (with its attention,
  delay and mistake draws), and a repeat may be repeated in its turn: a burst has a geometric
  number of repeats, p/(1 - p) on average. The form and any size of p are assumptions (no
  source we found gives a rate of repeated presses for teaching; ``study calibrate`` can fit one
  from live sessions); 0 (the default) judges every press.
- **fatigue**: sustained attention declines with time on task, as fewer detections and longer
  response times (the vigilance decrement; e.g. Rubinstein 2020, "Divergent response-time
  patterns in vigilance decrement tasks", J. Exp. Psychol. Hum. Percept. Perform.,
  doi:10.1037/xhp0000813). ε's decay already fades attention; in the n-th episode of the
  participant's session (counted over every condition and stage it acted in before, from 0)
  the reaction delay is (1 + ``fatigue_delay``·n) times the drawn one and
  η_n = min(η + ``fatigue_mistakes``·n, 0.5) (never below η): a tired person errs toward chance,
  not past it. Linear growth in episodes, and both sizes, are assumptions; the defaults 0 keep
  the thesis's teacher, who never tires.

Each run may have its own model (participants drawn from a population,
:mod:`study.participants.population`): every parameter above is then the run's own, and a
run's feedback is what a batch of one with its model gives.

Every draw comes from the run's own generator, one block per episode, so a run's feedback does
not depend on which other runs share its batch: the uniforms of attention, delay and mistakes,
then, only for a run whose teacher anticipates, the normals of its prediction error, then, only
for one that gives bursts, the uniforms of its repeats; a teacher without them draws as before.

Evaluative teachers
-------------------
The teacher of the TAMER and ACTAMER conditions watches the agent act and says "good" (+1) or
"bad" (-1) of what it just did, the human reward of TAMER (Knox & Stone 2009) that ACTAMER's
critic also learns (Vien & Ertel 2013). It is the corrective teacher's model with another
judgement: the same attention ε and its decay, mistakes η (here a mistake says "good" of a bad
action or the reverse), reaction delay, alternation cap (between the good and bad keys) and
satisfaction.

What "good" means: the corrective teacher (3.18) knows P_T(s) and compares the agent's action with it; the
evaluative teacher does the same, but can only say whether the action is acceptable. An action
a is good in s when it is as close to the oracle's as the agent could reasonably be asked to be:

- **discrete learners** (TAMER picks among the task's ``discrete_actions``): a is good when it
  is the action of the set nearest P_T(s), distances measured per dimension in units of the
  action range (ties are all good). A greedy TAMER agent whose Ĥ has learned these rewards picks
  exactly that action, the best the set allows;
- **continuous learners** (ACTAMER): a is good when every dimension is within ``tolerance`` of
  the action range of P_T(s), |a_d - P_T(s)_d| <= tolerance·(high_d - low_d). The default 0.25
  is half the spacing of the three-action sets the tasks give discrete learners ({-1, 0, +1}
  on [-1, 1]), so both kinds of agent are judged at the same resolution: with the default, an
  action of the three-action set is good under one rule exactly when it is under the other.

A finer tolerance would ask of an ACTAMER agent what no person can see; a rule on the sign alone
(good when a pushes the oracle's way) would call full force good wherever the oracle pushes at
all, and could not teach a graded action.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Annotated, Callable

import numba
import numpy as np
from annotated_types import Ge, Gt, Le, Lt
from pydantic.dataclasses import dataclass

from study.credit import Delay, History, credits, delay_steps
from study.interfaces import PARAMETERS, Count, Number


@dataclass(frozen=True, config=PARAMETERS)
class TeacherModel:
    """How a simulated teacher behaves; a protocol's ``[participants.teacher]``."""

    feedback_probability: Annotated[Number, Gt(0), Le(1)] = 0.5
    """ε in the first episode: the chance of feedback at each step (3.3.5)."""
    feedback_decay: Annotated[Number, Gt(0), Le(1)] = 0.95
    """ε is multiplied by this after every episode (4.4.1)."""
    mistake_probability: Annotated[Number, Ge(0), Lt(1)] = 0.0
    """η: the chance that feedback has the wrong sign (4.8)."""
    delay: Delay = "none"
    """Reaction delay density: a name from study.credit.DELAY_DENSITIES or a parametric spec."""
    min_alternation_s: Annotated[Number, Ge(0)] = 0.0
    """Shortest time between opposite feedback on one channel, in seconds."""
    min_interval_s: Annotated[Number, Ge(0)] = 0.0
    """Shortest time between any two feedbacks on one channel, in seconds (a tapping rate)."""
    satisfied_return: Number | None = None
    """Stop advising once episodes reach this return (none: never stop)."""
    satisfied_episodes: Annotated[Count, Ge(1)] = 3
    """How many consecutive satisfying episodes it takes to stop."""
    anticipation_s: Annotated[Number, Ge(0)] = 0.0
    """How far ahead the teacher predicts the state it judges, in seconds (0: the state it saw)."""
    prediction_spread: Annotated[Number, Ge(0)] = 0.0
    """The prediction's error per predicted step, in observation units: an assumption."""
    noticeable_error: Annotated[Number, Ge(0), Lt(1)] = 0.0
    """No correction where the action is within this fraction of the action range of the oracle's."""
    wait_for_effect: bool = False
    """Move and wait: no feedback on a channel about a state seen before the channel's last feedback."""
    burst_probability: Annotated[Number, Ge(0), Lt(1)] = 0.0
    """After a feedback, the chance that the next press the rate cap allows repeats the same key
    instead of being judged afresh (0: every press is judged)."""
    fatigue_delay: Annotated[Number, Ge(0)] = 0.0
    """The reaction delay grows by this fraction of itself per episode of the session: an assumption."""
    fatigue_mistakes: Annotated[Number, Ge(0), Le(0.5)] = 0.0
    """η grows by this per episode of the session, up to 0.5: an assumption."""
    policy: str | None = None
    """The id of a policy-search condition of the protocol, listed before, whose learned policy
    is P_T: the thesis's pre-trained P_pt (4.4.1, 4.7); None: the task's oracle."""
    population: str | None = None
    """A population file (relative to the protocol's folder) each simulated participant draws
    this model from once (:mod:`study.participants.population`); the fields written beside it
    apply to everyone."""
    profile: str | None = None
    """A profile file, one person's fitted model, every simulated participant's; the fields
    written beside it apply on top."""

    def __post_init__(self) -> None:
        one_source(self)


def one_source(model: object) -> None:
    """A model is drawn from a population or copied from a profile, not both."""
    if model.population is not None and model.profile is not None:
        raise ValueError("name a population or a profile, not both")


def window_length(delay: str, period: float) -> int:
    """How many past steps a delayed observer must remember: the credit window of its delay."""
    return len(credits(delay, period))


@numba.njit(cache=True)
def cap_alternation(signal: np.ndarray, last_sign: np.ndarray, last_time: np.ndarray, now: np.ndarray,
                    min_gap: np.ndarray, min_interval: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Drop feedback opposite to the channel's last one given less than ``min_gap`` seconds ago,
    and any feedback less than ``min_interval`` seconds after the channel's last; one compiled
    loop (numpy's ``np.where`` of each part, element by element).

    Parameters
    ----------
    signal, last_sign, last_time : array, shape (B, K)
        This step's feedback per channel, and each channel's last given sign and its time.
    now : array, shape (B, 1)
        The wall-clock time of this step, in seconds.
    min_gap, min_interval : array, shape (B, 1)
        Each run's own.

    Returns
    -------
    The capped signal and the updated ``last_sign`` and ``last_time``.
    """
    capped, sign, time = np.empty(signal.shape), np.empty(signal.shape), np.empty(signal.shape)
    for b in range(signal.shape[0]):
        for k in range(signal.shape[1]):
            since = now[b, 0] - last_time[b, k] + 1e-9  # step times are multiples of the period: no rounding in or out
            too_soon = (signal[b, k] == -last_sign[b, k] and since < min_gap[b, 0]) or since < min_interval[b, 0]
            capped[b, k] = 0.0 if too_soon else signal[b, k]
            given = capped[b, k] != 0
            sign[b, k] = capped[b, k] if given else last_sign[b, k]
            time[b, k] = now[b, 0] if given else last_time[b, k]
    return capped, sign, time


@numba.njit(cache=True)
def _attended(h: np.ndarray, given: np.ndarray, flip: np.ndarray, t: np.ndarray, wait: np.ndarray, judged: np.ndarray,
              last_time: np.ndarray) -> np.ndarray:
    """The judged signs h (B, K) where the teacher attends (``given``), flipped where it errs at its
    step t (``flip`` (B, max_steps, K)), and none on a channel of a run that waits for the effect
    (``wait`` (B, 1)) about a state seen at ``judged`` seconds, before its last feedback there.
    numpy's ``h * given``, ``np.where(flip, -h, h)`` and ``np.where(waiting, 0.0, h)``, element by element."""
    out = np.empty(h.shape)
    for b in range(h.shape[0]):
        for k in range(h.shape[1]):
            sign = h[b, k] * (1.0 if given[b] else 0.0)
            if flip[b, t[b], k]:
                sign = -sign
            if wait[b, 0] and judged[b] < last_time[b, k] - 1e-9:  # it judges states after its last feedback
                sign = 0.0
            out[b, k] = sign
    return out


class SimulatedTeacher:
    """What every simulated teacher shares: attention ε, mistakes η, delay, caps, bursts, fatigue
    and satisfaction, each with its run's parameters.

    A subclass says what it judges with :meth:`_judge`; ``channels`` is how many signs it gives
    per step (the action dimensions for corrections, 1 for a human reward), each with its own
    mistake draw and alternation cap.

    Parameters
    ----------
    model : TeacherModel, or a sequence of ``n_runs`` of them
        One model for every run, or each run's own (participants drawn from a population). A
        run's feedback is what a batch of one with its model gives.
    oracle : callable
        P_T, mapping observations (B, n) to actions (B, D).
    obs_dim, action_dim : int
    n_runs : int
    period : float
        Wall-clock seconds per control step.
    max_steps : int
        Longest episode, the size of each episode's block of random draws.
    channels : int
    forward : callable, optional
        The task's internal model, ``(obs (B, n), action (B, D)) -> next obs``; an anticipating
        teacher predicts with it.
    session : (array, array) of shape (B,), optional
        Each run's first episode within its participant's session and the session episode after
        its last, for fatigue; (0, 0) when left out.
    """

    def __init__(self, model: TeacherModel | Sequence[TeacherModel], oracle: Callable[[np.ndarray], np.ndarray],
                 obs_dim: int, action_dim: int, n_runs: int, period: float, max_steps: int, channels: int,
                 forward: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
                 session: tuple[np.ndarray, np.ndarray] | None = None):
        self.models = [model] * n_runs if isinstance(model, TeacherModel) else list(model)
        if len(self.models) != n_runs:
            raise ValueError(f"{len(self.models)} teacher models for {n_runs} runs")
        self.oracle = oracle
        self.period = period
        self.max_steps = max_steps
        self.session = session or (np.zeros(n_runs, dtype=int), np.zeros(n_runs, dtype=int))
        self.horizon = np.array([round(m.anticipation_s / period) for m in self.models])
        if self.horizon.any() and forward is None:
            raise ValueError("an anticipating teacher needs the task's internal model, and it has none")
        self.forward = forward
        self.error = np.zeros((n_runs, max_steps, obs_dim)) if self.horizon.any() else None
        self.min_gap = np.array([[m.min_alternation_s] for m in self.models])
        self.min_interval = np.array([[m.min_interval_s] for m in self.models])
        self.wait = np.array([[m.wait_for_effect] for m in self.models])
        self.burst = np.array([[m.burst_probability] for m in self.models])
        self.burst_u = np.zeros((n_runs, max_steps, channels)) if self.burst.any() else None
        self.pending = np.zeros((n_runs, channels), dtype=bool)  # a burst may repeat the channel's last key
        window = max(window_length(m.delay, period / self.fatigue(r, self.session[1][r]))
                     for r, m in enumerate(self.models))
        self.seen = History(n_runs, window, obs=(obs_dim,), action=(action_dim,))
        self.give = np.zeros((n_runs, max_steps), dtype=bool)
        self.delay = np.zeros((n_runs, max_steps), dtype=int)
        self.flip = np.zeros((n_runs, max_steps, channels), dtype=bool)
        self.last_sign = np.zeros((n_runs, channels))
        self.last_time = np.full((n_runs, channels), -np.inf)
        self.satisfied_streak = np.zeros(n_runs, dtype=int)

    def fatigue(self, run: int, session_episode: int) -> float:
        """How much longer the run's reaction delay is in this episode of the session: 1 + f·n."""
        return 1.0 + self.models[run].fatigue_delay * session_episode

    def start_episode(self, run: int, rng: np.random.Generator, episode: int) -> None:
        """Draw the run's feedback chances, delays and mistakes for a whole episode."""
        m = self.models[run]
        satisfied = self.satisfied_streak[run] >= m.satisfied_episodes
        epsilon = 0.0 if satisfied else m.feedback_probability * m.feedback_decay**episode
        n = int(self.session[0][run]) + episode  # the episode within the participant's session
        eta = max(m.mistake_probability, min(0.5, m.mistake_probability + m.fatigue_mistakes * n))
        u = rng.random((self.max_steps, 2 + self.flip.shape[2]))
        self.give[run] = u[:, 0] < epsilon
        delay = delay_steps(m.delay, self.period / self.fatigue(run, n), u[:, 1])
        self.delay[run] = np.minimum(delay, self.seen.length - 1)  # a tired delay past its session's end
        self.flip[run] = u[:, 2:] < eta
        # Later draws only for the runs whose model needs them, so the others draw as before.
        if self.horizon[run]:
            z = rng.standard_normal(self.error.shape[1:])
            self.error[run] = m.prediction_spread * np.sqrt(self.horizon[run]) * z
        if m.burst_probability:
            self.burst_u[run] = rng.random(self.burst_u.shape[1:])
        self.seen.start_episode(run)
        self.last_sign[run] = 0.0
        self.last_time[run] = -np.inf
        self.pending[run] = False

    def _signal(self, obs: np.ndarray, action: np.ndarray) -> np.ndarray:
        """This step's signs (B, channels): the judgement of the delayed pair, given, flipped, a
        burst's repeat, capped."""
        self.seen.push(obs=obs, action=action)
        runs, t = np.arange(len(obs)), self.seen.steps - 1  # the step within the episode
        delay = self.delay[runs, t]
        given = self.give[runs, t] & self.seen.seen(delay)
        action = self.seen.recall("action", delay)
        h = self._judge(self._anticipate(self.seen.recall("obs", delay), action, t, given), action)
        h = _attended(h, given, self.flip, t, self.wait, (t - delay) * self.period, self.last_time)
        now = (t * self.period)[:, None]
        if self.burst_u is not None:
            h = self._repeat(h, t, now)
        h, self.last_sign, self.last_time = cap_alternation(
            h, self.last_sign, self.last_time, now, self.min_gap, self.min_interval)
        self.pending |= h != 0
        return h

    def _repeat(self, h: np.ndarray, t: np.ndarray, now: np.ndarray) -> np.ndarray:
        """Bursts: at the first press the rate cap allows after a feedback, the channel's last key
        again with the run's burst probability, else the fresh judgement ``h``."""
        allowed = ~(now - self.last_time + 1e-9 < self.min_interval)  # as cap_alternation's rate cap
        due = self.pending & allowed
        repeat = due & (self.burst_u[np.arange(len(h)), t] < self.burst)
        self.pending &= ~due  # decided now; a repeat is a press, and may be repeated in its turn
        return np.where(repeat, self.last_sign, h)

    def _anticipate(self, obs: np.ndarray, action: np.ndarray, t: np.ndarray, given: np.ndarray) -> np.ndarray:
        """The state the teacher predicts its run's horizon of steps after ``obs`` if ``action`` is
        held, with its error; ``obs`` itself for a run that does not anticipate, or for every run
        when none gets feedback now (the rollout costs a model step per predicted step)."""
        if self.error is None or not given.any():
            return obs
        for k in range(self.horizon.max()):
            obs = np.where((k < self.horizon)[:, None], self.forward(obs, action), obs)
        return obs + self.error[np.arange(len(obs)), t]

    def _judge(self, obs: np.ndarray, action: np.ndarray) -> np.ndarray:
        """The true signs (B, channels) for actions (B, D) taken in observations (B, n)."""
        raise NotImplementedError

    def end_episode(self, run: int, episode_return: float) -> None:
        """Update the run's satisfaction with the episode it just saw; once satisfied, for good."""
        m = self.models[run]
        if self.satisfied_streak[run] >= m.satisfied_episodes:
            return
        reached = m.satisfied_return is not None and episode_return >= m.satisfied_return
        self.satisfied_streak[run] = self.satisfied_streak[run] + 1 if reached else 0

    def snapshot(self, run: int) -> dict[str, np.ndarray]:
        return {"satisfied_streak": self.satisfied_streak[run : run + 1].copy()}

    def restore(self, run: int, snapshot: dict[str, np.ndarray]) -> None:
        self.satisfied_streak[run] = snapshot["satisfied_streak"][0]


class CorrectiveTeacher(SimulatedTeacher):
    """A batch of simulated corrective teachers, one per run: h = sign(P_T(s) - P(s)) (3.18).

    Parameters
    ----------
    model : TeacherModel, or a sequence of one per run
    oracle : callable
        P_T, mapping observations (B, n) to actions (B, D).
    obs_dim, action_dim : int
    n_runs : int
    period : float
        Wall-clock seconds per control step.
    max_steps : int
        Longest episode, the size of each episode's block of random draws.
    channels : int, optional
        The signs per step, when they are not one per action dimension (:class:`EffectorTeacher`).
    forward : callable, optional
        The task's internal model, for an anticipating teacher.
    session : (array, array), optional
        Each run's place in its participant's session, for fatigue (:class:`SimulatedTeacher`).
    action_span : array, shape (D,), optional
        high - low of the action range, the unit of ``noticeable_error`` (required when it is > 0).
    """

    kind = "correction"

    def __init__(self, model: TeacherModel | Sequence[TeacherModel], oracle: Callable[[np.ndarray], np.ndarray],
                 obs_dim: int, action_dim: int, n_runs: int, period: float, max_steps: int,
                 channels: int | None = None, forward: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
                 session: tuple[np.ndarray, np.ndarray] | None = None, action_span: np.ndarray | None = None):
        super().__init__(model, oracle, obs_dim, action_dim, n_runs, period, max_steps, channels=channels or action_dim,
                         forward=forward, session=session)
        noticeable = np.array([[m.noticeable_error] for m in self.models])  # (B, 1)
        if noticeable.any() and action_span is None:
            raise ValueError("a noticeable error is a fraction of the action range, and this teacher has none")
        self.noticeable = None if action_span is None else noticeable * np.asarray(action_span, float)

    def feedback(self, obs: np.ndarray, action: np.ndarray) -> np.ndarray:
        """The corrections h (B, channels) for the step just executed with ``action`` in ``obs``."""
        return self._signal(obs, action)

    def _judge(self, obs: np.ndarray, action: np.ndarray) -> np.ndarray:
        error = self.oracle(obs) - action
        if self.noticeable is None:
            return np.sign(error)
        return np.where(np.abs(error) > self.noticeable, np.sign(error), 0.0)


class EffectorTeacher(CorrectiveTeacher):
    """Corrective teachers who watch the task's effector, not its actions: h = sign(X_T(s) - X(s))
    per task-space axis, X(s) where the effector is and X_T(s) where the reference movement has
    it at the same moment (:class:`tasks.base.EffectorTask`); a person sees the arm's hand, not
    its forcing terms. Attention, mistakes, delay, cap and satisfaction are the corrective
    teacher's.

    Parameters
    ----------
    reference, effector : callable
        The task's ``reference_effector`` and ``effector``, observations (B, n) to (B, K).
    channels : int
        K, the task-space axes.
    Others as :class:`CorrectiveTeacher`.
    """

    def __init__(self, model: TeacherModel | Sequence[TeacherModel], reference: Callable[[np.ndarray], np.ndarray],
                 effector: Callable[[np.ndarray], np.ndarray], obs_dim: int, action_dim: int, n_runs: int,
                 period: float, max_steps: int, channels: int,
                 forward: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
                 session: tuple[np.ndarray, np.ndarray] | None = None):
        if any(m.noticeable_error for m in ([model] if isinstance(model, TeacherModel) else model)):
            raise ValueError("this task's teacher watches its effector; noticeable_error is a fraction of the action range")
        super().__init__(model, reference, obs_dim, action_dim, n_runs, period, max_steps, channels, forward, session)
        self.effector = effector

    def _judge(self, obs: np.ndarray, action: np.ndarray) -> np.ndarray:
        return np.sign(self.oracle(obs) - self.effector(obs))


def good_actions(target: np.ndarray, action: np.ndarray, low: np.ndarray, high: np.ndarray,
                 tolerance: float = 0.25, actions: np.ndarray | None = None) -> np.ndarray:
    """Where the agent's action is good: the evaluative teacher's judgement without noise.

    Parameters
    ----------
    target : array, shape (B, D)
        The oracle's actions P_T(s).
    action : array, shape (B, D)
        The agent's actions.
    low, high : array, shape (D,)
        The action range.
    tolerance : float
        For continuous actions: the largest acceptable error per dimension, as a fraction of the
        range.
    actions : array, shape (A, D), optional
        A discrete learner's action set; then an action is good when it is (one of) the member(s)
        nearest the target.

    Returns
    -------
    array of bool, shape (B,)

    Examples
    --------
    >>> low, high = np.array([-1.0]), np.array([1.0])
    >>> good_actions(np.array([[0.3], [0.3]]), np.array([[0.7], [0.9]]), low, high).tolist()
    [True, False]
    >>> good_actions(np.array([[0.7], [0.7]]), np.array([[1.0], [0.0]]), low, high,
    ...              actions=np.array([[-1.0], [0.0], [1.0]])).tolist()
    [True, False]
    """
    span = high - low
    if actions is None:
        return np.all(np.abs(action - target) <= tolerance * span, axis=1)
    distance = np.linalg.norm((actions[None, :, :] - target[:, None, :]) / span, axis=2)  # (B, A)
    own = np.linalg.norm((action - target) / span, axis=1)
    return own <= distance.min(axis=1) + 1e-12


class EvaluativeTeacher(SimulatedTeacher):
    """A batch of simulated evaluative teachers, one per run: a human reward in {-1, 0, +1}.

    Parameters
    ----------
    model : TeacherModel, or a sequence of one per run
        ε, its decay, η, delay, alternation cap and satisfaction, as for corrections.
    oracle : callable
        P_T, mapping observations (B, n) to actions (B, D).
    obs_dim, action_dim : int
    n_runs : int
    period : float
        Wall-clock seconds per control step.
    max_steps : int
        Longest episode, the size of each episode's block of random draws.
    action_low, action_high : array, shape (D,)
        The task's action range, the unit of the judgement.
    actions : array, shape (A, D), optional
        The discrete learner's action set (TAMER); leave out for a continuous learner (ACTAMER).
    tolerance : float
        For continuous learners, the acceptable error per dimension as a fraction of the range.
    forward : callable, optional
        The task's internal model, for an anticipating teacher.
    session : (array, array), optional
        Each run's place in its participant's session, for fatigue (:class:`SimulatedTeacher`).

    Notes
    -----
    Per step, with a = the action d steps back in s (d the reaction delay)::

        r = +1 if a is good in s (see the module notes) else -1,   with probability ε, else 0
        r ← -r                                                       with probability η

    The random block of an episode is ``max_steps`` rows of (attention, delay, mistake)
    uniforms, drawn in ``start_episode``.
    """

    kind = "evaluation"

    def __init__(self, model: TeacherModel | Sequence[TeacherModel], oracle: Callable[[np.ndarray], np.ndarray],
                 obs_dim: int, action_dim: int, n_runs: int, period: float, max_steps: int, *,
                 action_low: np.ndarray, action_high: np.ndarray, actions: np.ndarray | None = None,
                 tolerance: float = 0.25, forward: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
                 session: tuple[np.ndarray, np.ndarray] | None = None):
        if not 0 < tolerance <= 1:
            raise ValueError(f"tolerance is a fraction of the action range in (0, 1], not {tolerance}")
        super().__init__(model, oracle, obs_dim, action_dim, n_runs, period, max_steps, channels=1, forward=forward,
                         session=session)
        self.low = np.asarray(action_low, dtype=float)
        self.high = np.asarray(action_high, dtype=float)
        self.actions = None if actions is None else np.asarray(actions, dtype=float)
        self.tolerance = tolerance

    def feedback(self, obs: np.ndarray, action: np.ndarray) -> np.ndarray:
        """The human rewards (B,) for the step just executed with ``action`` in ``obs``."""
        return self._signal(obs, action)[:, 0]

    def _judge(self, obs: np.ndarray, action: np.ndarray) -> np.ndarray:
        good = good_actions(self.oracle(obs), action, self.low, self.high, self.tolerance, self.actions)
        return np.where(good, 1.0, -1.0)[:, None]
