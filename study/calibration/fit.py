"""A participant's teacher model, fitted to their replayed corrective episodes.

:func:`fit_participant` runs the estimators of :mod:`study.calibration.estimators` in order (the
horizon and delay first, since the refractory window and the attention's weights depend on
them), then bootstraps over episodes for the intervals. The result keeps what the report draws:
the horizon's profile likelihood, the delay histogram against the fitted log-normal, and the
presses per episode against the fitted ε decay.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from study.calibration import estimators as est
from study.calibration.sessions import CalibrationError, LiveEpisode
from study.calibration.sizes import BOOTSTRAP, MIN_CORRECTIONS, MIN_EPISODES
from study.credit import delay_spec
from tasks import Task, control_period
from tasks.base import internal_model, watches_effector

#: The horizons a bootstrap replicate chooses among: those within this log-likelihood of the best.
CANDIDATE_BOUND = 4.0

#: The fitted parameters, in the order they are reported; delay_median_s and delay_sigma make
#: the TeacherModel's ``delay``.
PARAMETERS = ("feedback_probability", "feedback_decay", "mistake_probability", "delay_median_s", "delay_sigma",
              "min_interval_s", "anticipation_s")


@dataclass(frozen=True)
class ParticipantFit:
    """A participant's fitted teacher model.

    Attributes
    ----------
    participant : str
    estimates : dict
        Each of :data:`PARAMETERS` -> its estimate (seconds for times).
    intervals : dict
        Each of :data:`PARAMETERS` -> its 95% interval (low, high).
    lead_s, lead_interval_s : float, (float, float)
        The delay's median less the horizon, and its interval: how far the judged state is ahead
        of the press, what the presses identify best (:mod:`study.calibration.estimators`).
    episodes, corrections : int
        What the fit saw.
    seconds : float
        The live time of those episodes (steps × control period).
    period : float
        The control period T, the resolution of every time fitted.
    horizons : DataFrame
        ``anticipation_s``, ``log_likelihood``: the horizon's profile likelihood.
    delays : DataFrame
        ``delay_s``, ``observed`` (the EM's free histogram), ``fitted`` (the log-normal's mass).
    rates : DataFrame
        ``episode`` (k within the run), ``presses``, ``expected`` (under the fitted ε_k and w_t),
        ``open_steps`` (steps out of the refractory window), ``epsilon`` (the fitted ε_k).
    """

    participant: str
    estimates: dict[str, float]
    intervals: dict[str, tuple[float, float]]
    lead_s: float
    lead_interval_s: tuple[float, float]
    episodes: int
    corrections: int
    seconds: float
    period: float
    horizons: pd.DataFrame
    delays: pd.DataFrame
    rates: pd.DataFrame

    def teacher(self) -> dict[str, float | str]:
        """The fit as a protocol's ``[participants.teacher]`` (TeacherModel's fields)."""
        e = self.estimates
        return {"feedback_probability": e["feedback_probability"], "feedback_decay": e["feedback_decay"],
                "mistake_probability": e["mistake_probability"],
                "delay": delay_spec("lognormal", median=round(e["delay_median_s"], 4),
                                    sigma=round(e["delay_sigma"], 4)),
                "min_interval_s": e["min_interval_s"], "anticipation_s": e["anticipation_s"]}


def concatenate(episodes: list[LiveEpisode]) -> est.Steps:
    """One participant's episodes as one :class:`~study.calibration.estimators.Steps`."""
    lengths = [len(e.obs) for e in episodes]
    return est.Steps(np.concatenate([e.obs for e in episodes]), np.concatenate([e.action for e in episodes]),
                     np.concatenate([e.signal for e in episodes]), np.repeat(np.arange(len(episodes)), lengths),
                     np.concatenate([np.arange(n) for n in lengths]), np.array([e.episode for e in episodes]))


def teacher_judgement(task: Task):
    """The corrective teacher's unsigned judgement of the task, as the simulated one's: P_T(s) - a,
    or the reference effector's position minus the effector's."""
    if watches_effector(task):
        return lambda obs, action: task.reference_effector(obs) - task.effector(obs)
    return lambda obs, action: task.oracle(obs) - action


def horizon_grid(task: Task) -> list[int]:
    """The horizons tried, in steps: 0 to :data:`MAX_HORIZON_S` every :data:`HORIZON_STEP_S` (0
    alone for a task with no internal model)."""
    period = control_period(task)
    if internal_model(task) is None:
        return [0]
    spacing = max(1, round(est.HORIZON_STEP_S / period))
    return list(range(0, round(est.MAX_HORIZON_S / period) + 1, spacing))


def check_enough(participant: str, episodes: list[LiveEpisode]) -> None:
    """Refuse, in one line, a participant with too few corrections or episodes to fit."""
    corrections = int(sum(np.count_nonzero(e.signal) for e in episodes))
    if corrections < MIN_CORRECTIONS or len(episodes) < MIN_EPISODES:
        raise CalibrationError(f"{participant}: {corrections} corrections in {len(episodes)} "
                               f"episode{'s' * (len(episodes) != 1)} of corrective "
                               f"conditions; a fit needs at least {MIN_CORRECTIONS} corrections and {MIN_EPISODES} "
                               "episodes")


def fit_participant(participant: str, episodes: list[LiveEpisode], task: Task, rng: np.random.Generator,
                    bootstrap: int = BOOTSTRAP) -> ParticipantFit:
    """Fit the teacher model to one participant's corrective episodes (module notes)."""
    check_enough(participant, episodes)
    steps, period = concatenate(episodes), control_period(task)
    n_delays = math.ceil(est.MAX_DELAY_S / period) + 1
    horizons = horizon_grid(task)
    g = est.judgements(steps, horizons, teacher_judgement(task), internal_model(task))
    signs = [est.signs(steps, g[i], n_delays) for i in range(len(horizons))]
    profile = [est.fit_delay(s, period, np.ones(len(s.agree))) for s in signs]
    likelihoods = np.array([f.log_likelihood for f in profile])
    # A replicate re-selects the horizon among those the data do not rule out by far.
    candidates = np.flatnonzero(likelihoods.max() - likelihoods <= CANDIDATE_BOUND)
    fitted = Horizons(steps, g, signs, profile, period, candidates)
    point = fitted.refit(np.ones(steps.episodes, dtype=int))
    replicates = [fitted.refit(rng.multinomial(steps.episodes, np.full(steps.episodes, 1 / steps.episodes)))
                  for _ in range(bootstrap)]
    estimates = point.estimates | {"anticipation_s": horizons[point.horizon] * period}
    intervals = {name: _percentiles([r.estimates[name] for r in replicates]) for name in point.estimates}
    intervals["anticipation_s"] = _percentiles([horizons[r.horizon] * period for r in replicates])
    lead = estimates["delay_median_s"] - estimates["anticipation_s"]
    leads = _percentiles([r.estimates["delay_median_s"] - horizons[r.horizon] * period for r in replicates])
    low, high = intervals["min_interval_s"]  # every r in ((g-1)T, gT] gives the same presses
    intervals["min_interval_s"] = (max(0.0, low - period), high)
    observed, _ = est.delay_em(signs[point.horizon], np.ones(len(signs[0].agree)))
    lognormal = est.delay_pmf(estimates["delay_median_s"], estimates["delay_sigma"], period, n_delays)
    return ParticipantFit(
        participant, {name: estimates[name] for name in PARAMETERS}, {name: intervals[name] for name in PARAMETERS},
        lead, leads, steps.episodes, len(signs[0].agree), len(steps.step) * period, period,
        pd.DataFrame({"anticipation_s": np.array(horizons) * period, "log_likelihood": likelihoods}),
        pd.DataFrame({"delay_s": np.arange(n_delays) * period, "observed": observed, "fitted": lognormal}),
        point.rates)


@dataclass(frozen=True)
class _Refit:
    horizon: int  # its index in the grid
    estimates: dict[str, float]
    rates: pd.DataFrame | None


@dataclass(frozen=True)
class Horizons:
    """The judgements and presses at every horizon, and the point fits that start each refit."""

    steps: est.Steps
    g: np.ndarray
    signs: list[est.Signs]
    profile: list[est.DelayFit]
    period: float
    candidates: np.ndarray

    def refit(self, multiplicity: np.ndarray) -> _Refit:
        """Horizon, delay, η, refractory time, ε0 and decay, each episode counted ``multiplicity``
        times (all ones: the point estimate; a multinomial draw: a bootstrap replicate)."""
        steps, period = self.steps, self.period
        at, _, _ = steps.presses
        weights = multiplicity[steps.episode[at]]
        fits = {h: est.fit_delay(self.signs[h], period, weights, self.profile[h]) for h in self.candidates}
        horizon = max(fits, key=lambda h: fits[h].log_likelihood)
        delay = fits[horizon]
        gaps, gap_episode = est.press_gaps(steps)
        refractory = int(est.weighted_quantile(gaps, multiplicity[gap_episode], est.GAP_QUANTILE)) if len(gaps) else 1
        pmf = est.delay_pmf(delay.median_s, delay.sigma, period, self.signs[horizon].n_delays)
        open_ = est.eligible(steps, refractory)
        w = est.judged_weight(steps, self.g[horizon], pmf, open_)
        counted = open_.any(axis=1)
        pressed = (steps.signal != 0).any(axis=1)
        k = steps.index[steps.episode]
        epsilon0, decay = est.fit_attention(pressed[counted], w[counted], k[counted],
                                            multiplicity[steps.episode][counted])
        estimates = {"feedback_probability": epsilon0, "feedback_decay": decay, "mistake_probability": delay.eta,
                     "delay_median_s": delay.median_s, "delay_sigma": delay.sigma,
                     "min_interval_s": refractory * period}
        rates = None
        if (multiplicity == 1).all():
            frame = pd.DataFrame({"episode": k[counted], "presses": pressed[counted],
                                  "expected": epsilon0 * decay ** k[counted] * w[counted], "open_steps": 1})
            rates = frame.groupby("episode", as_index=False).sum()
            rates["epsilon"] = epsilon0 * decay ** rates["episode"]
        return _Refit(int(horizon), estimates, rates)


def _percentiles(values: list[float]) -> tuple[float, float]:
    low, high = np.percentile(values, [2.5, 97.5])
    return float(low), float(high)
