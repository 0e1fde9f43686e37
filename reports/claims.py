"""The thesis's claims beside this study's numbers, each with a verdict by one written rule.

A claim names a metric of :data:`METRICS`, which this module owns. Every metric is measured on
the study's runs, and again on 1,000 resamples of them (the runs of each condition drawn with
replacement), which gives our number a 95% percentile interval. The verdict follows the metric's
kind, and nothing else:

- **a number** (episodes, an episode, a ratio, a value, a share): *agrees* when the thesis's
  number lies in our interval, or ours lies within :data:`TOLERANCE` (20%) of it. Otherwise the
  verdict says which way ours lies: *faster* or *slower than the thesis* for episodes to
  reach something, *earlier* or *later* for the episode at which one condition passes another,
  *higher* or *lower* for ratios, values and shares. Faster is not agreement.
- **a direction** (one condition above or below another): *agrees* when the interval of the
  difference excludes 0 on the thesis's side; *disagrees* when it excludes 0 on the other side;
  *inconclusive* when it includes 0.

Before any of that, a claim is *not judged* where it cannot be: *needs live participants* when
it is about people and the study's participants are simulated (our number is shown for
reference); *not judged at --scale quick* when the quick scale lacks what the claim needs (the
episodes it names; episodes as long as the protocol's, for returns and evaluations;
runs as long as the protocol's, for whatever depends on where they end: final returns, criteria
relative to them, final policies); *not
measurable* when a condition it names has no episodes, or the metric has no value (a criterion
never reached, a measure that is not positive).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from reports import stats
from study.protocol.schema import Claim

#: Relative difference to the thesis's number within which ours agrees.
TOLERANCE = 0.2
#: Resamples of the runs for the interval of every number.
RESAMPLES = 1000

#: The classes of a claims summary, in the order it lists them.
CLASSES = ("agrees", "faster", "disagrees", "inconclusive", "not judged")
#: How each verdict counts in a claims summary.
SUMMARY = {"agrees": "agrees", "faster than the thesis": "faster", "earlier than the thesis": "faster",
           "slower than the thesis": "disagrees", "later than the thesis": "disagrees",
           "higher than the thesis": "disagrees", "lower than the thesis": "disagrees", "disagrees": "disagrees",
           "inconclusive": "inconclusive", "not measurable": "not judged", "not judged at --scale quick": "not judged",
           "needs live participants": "not judged"}


@dataclass(frozen=True)
class Measured:
    """What claims are checked against: one study's analysed stage.

    Attributes
    ----------
    episodes : DataFrame
        The analysed stage's episodes (numbered from 1), the analysed value as ``episode_return``.
    final_window, criterion, baseline : the protocol's analysis settings.
    metrics : DataFrame, optional
        The evaluation measures (:meth:`study.store.Store.metrics`).
    finished : str, optional
        The evaluation measure that is 1 when an episode ended before its time limit (the task's
        ``finished_measure``); the others are measured on finished episodes only.
    quick : bool
        The study ran at ``--scale quick``.
    shortened : bool
        Its episodes are shorter than the protocol's (the quick scale caps them).
    live : bool
        Its participants are people.
    seed : int
        Of the resamples.
    """

    episodes: pd.DataFrame
    final_window: int
    criterion: float = 0.95
    baseline: float = 0.0
    metrics: pd.DataFrame | None = None
    finished: str | None = None
    quick: bool = False
    shortened: bool = False
    live: bool = False
    seed: int = 0
    runs: dict[str, np.ndarray] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "runs", {c: stats.run_matrix(g) for c, g in self.episodes.groupby("condition", sort=False)})


class View:
    """The runs of each condition, as recorded or resampled: what a metric is computed from.

    With ``draws`` of shape (R,) the view is the study itself; with draws of shape (B, R) it is B
    resamples at once, and every array a metric returns has that leading axis.
    """

    def __init__(self, measured: Measured, draws: dict[str, np.ndarray] | None = None):
        self.measured = measured
        self.draws = draws or {c: np.arange(len(m)) for c, m in measured.runs.items()}

    def curve(self, condition: str) -> np.ndarray:
        """The mean curve over the runs, shape (..., episodes)."""
        return self.measured.runs[condition][self.draws[condition]].mean(axis=-2)

    def final(self, condition: str) -> np.ndarray:
        """The mean curve's final value: the mean of its last ``final_window`` episodes."""
        return self.curve(condition)[..., -self.measured.final_window:].mean(axis=-1)

    def run_finals(self, condition: str) -> np.ndarray:
        """Each run's final value, shape (..., runs)."""
        return self.measured.runs[condition][..., -self.measured.final_window:].mean(axis=-1)[self.draws[condition]]

    def criterion_episodes(self, condition: str) -> np.ndarray:
        m = self.measured
        return stats.criterion_episodes(self.curve(condition), m.criterion, m.final_window, m.baseline)

    def measure(self, condition: str, name: str) -> np.ndarray:
        """The mean of an evaluation measure over the finished episodes of the condition's runs."""
        per_run = self.measured_runs(condition, name)
        return per_run[self.draws.get(f"{condition}:{name}", np.arange(len(per_run)))].mean(axis=-1)

    def measured_runs(self, condition: str, name: str) -> np.ndarray:
        """Per evaluated run, the mean of a measure over its finished episodes (runs with none left out)."""
        return measure_per_run(self.measured, condition, name)


def measure_per_run(measured: Measured, condition: str, name: str) -> np.ndarray:
    rows = measured.metrics[measured.metrics["condition"] == condition]
    if measured.finished is not None and name != measured.finished:
        finished = rows[rows["name"] == measured.finished].set_index(["participant", "run", "episode"])["value"]
        rows = rows[rows["name"] == name].set_index(["participant", "run", "episode"])
        rows = rows[finished.reindex(rows.index).to_numpy() == 1].reset_index()
    else:
        rows = rows[rows["name"] == name]
    return rows.groupby(["participant", "run"])["value"].mean().to_numpy()


def resampled(measured: Measured, claim: Claim) -> View:
    """:data:`RESAMPLES` resamples of the runs of every condition the claim names."""
    rng = np.random.default_rng(measured.seed)
    draws = {c: rng.integers(0, len(m), size=(RESAMPLES, len(m))) for c, m in measured.runs.items()}
    if claim.measure is not None:
        for c in (claim.condition, claim.reference):
            n = len(measure_per_run(measured, c, claim.measure))
            draws[f"{c}:{claim.measure}"] = rng.integers(0, max(n, 1), size=(RESAMPLES, n))
    return View(measured, draws)


# --- the metrics: each maps a view to a number per resample -----------------------------------


def _criterion_episodes(c: Claim, v: View) -> np.ndarray:
    return v.criterion_episodes(c.condition)


def _criterion_ratio(c: Claim, v: View) -> np.ndarray:
    return v.criterion_episodes(c.condition) / v.criterion_episodes(c.reference)


def _first_episode_at_least(c: Claim, v: View) -> np.ndarray:
    return stats.first_reaching(v.curve(c.condition), c.threshold)


def _mean_difference(c: Claim, v: View) -> np.ndarray:
    return (v.curve(c.condition)[..., : c.episodes] - v.curve(c.reference)[..., : c.episodes]).mean(axis=-1)


def _first_episode_above(c: Claim, v: View) -> np.ndarray:
    a, b = v.curve(c.condition), v.curve(c.reference)
    common = min(a.shape[-1], b.shape[-1])
    return stats.first_reaching(a[..., :common] - b[..., :common], 0.0)


def _ratio_at_episode(c: Claim, v: View) -> np.ndarray:
    return v.curve(c.condition)[..., c.episodes - 1] / v.curve(c.reference)[..., c.episodes - 1]


def _value_at_episode(c: Claim, v: View) -> np.ndarray:
    return v.final(c.condition) if c.episodes is None else v.curve(c.condition)[..., c.episodes - 1]


def _improvement(c: Claim, v: View) -> np.ndarray:
    def gain(condition: str) -> np.ndarray:
        return v.final(condition) - v.curve(condition)[..., 0]

    return gain(c.condition) - gain(c.reference)


def _final_difference(c: Claim, v: View) -> np.ndarray:
    return v.final(c.condition) - v.final(c.reference)


def _final_ratio(c: Claim, v: View) -> np.ndarray:
    return v.final(c.condition) / v.final(c.reference)


def _above_best_run(c: Claim, v: View) -> np.ndarray:
    """The condition's final value minus the best final value among the reference's runs, all
    of them as recorded: the level of the policy a teacher follows (P_pt, the best run)."""
    best = v.measured.runs[c.reference][:, -v.measured.final_window:].mean(axis=-1).max()
    return v.final(c.condition) - best


def _reach_ratio(c: Claim, v: View) -> np.ndarray:
    """Episodes for the condition to reach the reference's mean return at episode ``episodes``,
    in units of ``episodes``: "needs 7× more episodes to reach what the other had after 20"."""
    level = v.curve(c.reference)[..., c.episodes - 1]
    return stats.first_reaching(v.curve(c.condition), level) / c.episodes


def _change_difference(c: Claim, v: View) -> np.ndarray:
    """How much each run's return changes from one episode to the next, from episode
    ``episodes`` (or the first) on: the thesis's stability, "the smallest changes in the
    performance from one episode to the next" (3.3.3); condition minus reference."""
    start = (c.episodes or 1) - 1

    def change(condition: str) -> np.ndarray:
        runs = v.measured.runs[condition][:, start:]
        return np.abs(np.diff(runs, axis=-1)).mean(axis=-1)[v.draws[condition]].mean(axis=-1)

    return change(c.condition) - change(c.reference)


def _episodes_ahead(c: Claim, v: View) -> np.ndarray:
    """How many episodes the condition's curve, from episode ``episodes`` on, lies to the left of
    the reference's: for each of those episodes, how much later the reference first reaches the
    condition's best mean return so far, both curves taken as their best so far; the median over
    the episodes. Where the reference never reaches the level it counts as infinitely later, so
    a median the reference never reaches is not measurable."""
    ours = np.atleast_2d(np.maximum.accumulate(v.curve(c.condition), axis=-1))[:, c.episodes - 1:]
    theirs = np.atleast_2d(np.maximum.accumulate(v.curve(c.reference), axis=-1))
    at = np.arange(c.episodes, c.episodes + ours.shape[-1])
    first = np.array([np.searchsorted(t, o) + 1.0 for t, o in zip(theirs, ours)])  # t is sorted
    later = np.where(first <= theirs.shape[-1], first - at, np.inf)
    median = np.median(later, axis=-1)
    return np.where(np.isfinite(median), median, np.nan).reshape(np.shape(v.curve(c.condition))[:-1])


def _reduction(c: Claim, v: View) -> np.ndarray:
    """The share by which the condition's cost at episode ``episodes`` is below the reference's at
    its first episode, returns being minus costs: 1 - R_c[N] / R_r[1] ("the error is decreased by
    79.83%", 5.5.1)."""
    return 1.0 - v.curve(c.condition)[..., c.episodes - 1] / v.curve(c.reference)[..., 0]


def _best_run(c: Claim, v: View) -> np.ndarray:
    return v.run_finals(c.condition).max(axis=-1)


def _success_fraction(c: Claim, v: View) -> np.ndarray:
    return (v.run_finals(c.condition) >= c.threshold).mean(axis=-1)


def _metric_ratio(c: Claim, v: View) -> np.ndarray:
    a, b = v.measure(c.condition, c.measure), v.measure(c.reference, c.measure)
    return np.where((a > 0) & (b > 0), a / np.where(b > 0, b, 1.0), np.nan)


@dataclass(frozen=True)
class ClaimMetric:
    """One kind of claim: how it is measured, the claim's fields it needs, what it says, and the
    kind of verdict it gets.

    Attributes
    ----------
    measure : callable
        ``measure(claim, view)`` -> the number (per resample).
    needs : tuple of str
        The claim's fields it needs; the protocol schema checks them (:func:`study.protocol.files.parse`).
    describe : callable
        ``describe(claim)`` -> what it measures, in words.
    kind : str
        ``episodes`` (to reach something: faster/slower), ``crossing`` (the episode one condition
        passes another: earlier/later), ``number`` (higher/lower), or ``direction``.
    full_length : bool
        It needs episodes as long as the protocol's: it compares returns, which shorter episodes
        cap, or evaluation episodes, which the time limit censors.
    whole_run : callable
        ``whole_run(claim)`` -> it depends on where the runs end (a final return, a criterion
        relative to it, the final policies), so it needs as many episodes as the protocol's.
    share : bool
        Its number is a share, shown as a percentage.
    unit : callable
        ``unit(claim)`` -> the episodes in one unit of an ``episodes`` number (1, or the
        ``episodes`` a ratio of episodes is relative to): whether the run was long enough to
        reach the thesis's number.
    reference_episodes : bool
        The reference too needs the claim's ``episodes``; False where only its first counts.
    """

    measure: Callable[[Claim, View], np.ndarray]
    needs: tuple[str, ...]
    describe: Callable[[Claim], str]
    kind: str
    full_length: bool = False
    whole_run: Callable[[Claim], bool] = lambda claim: False
    share: bool = False
    unit: Callable[[Claim], int] = lambda claim: 1
    reference_episodes: bool = True


def _always(claim: Claim) -> bool:
    return True


def _from(claim: Claim) -> str:
    return f" from episode {claim.episodes} on" if claim.episodes else ""


def _threshold(claim: Claim) -> str:
    return "" if claim.threshold is None else f"{claim.threshold:,g}"


#: The claim metrics, by name: what a protocol's ``[[analysis.claims]]`` may ask for.
METRICS = {
    "criterion_episodes": ClaimMetric(
        _criterion_episodes, ("thesis_value",),
        lambda c: f"episodes for the mean return of {c.condition} to reach the criterion", "episodes",
        whole_run=_always),
    "criterion_ratio": ClaimMetric(
        _criterion_ratio, ("reference", "thesis_value"),
        lambda c: f"episodes to criterion, {c.condition} / {c.reference}", "number", whole_run=_always),
    "first_episode_at_least": ClaimMetric(
        _first_episode_at_least, ("threshold", "thesis_value"),
        lambda c: f"first episode where the mean return of {c.condition} reaches {_threshold(c)}", "episodes",
        full_length=True),
    "mean_difference": ClaimMetric(
        _mean_difference, ("reference", "episodes", "direction"),
        lambda c: f"mean return of {c.condition} minus {c.reference}, episodes 1-{c.episodes}", "direction",
        full_length=True),
    "first_episode_above": ClaimMetric(
        _first_episode_above, ("reference", "thesis_value"),
        lambda c: f"first episode where the mean return of {c.condition} reaches {c.reference}'s", "crossing",
        full_length=True),
    "ratio_at_episode": ClaimMetric(
        _ratio_at_episode, ("reference", "episodes", "thesis_value"),
        lambda c: f"mean return of {c.condition} / {c.reference} at episode {c.episodes}", "number", full_length=True),
    "value_at_episode": ClaimMetric(
        _value_at_episode, ("thesis_value",),
        lambda c: f"mean return of {c.condition} at " + (f"episode {c.episodes}" if c.episodes else "the end (final return)"),
        "number", full_length=True, whole_run=lambda c: c.episodes is None),
    "improvement": ClaimMetric(
        _improvement, ("reference", "direction"),
        lambda c: f"final minus first return, {c.condition} minus {c.reference}", "direction", whole_run=_always),
    "final_difference": ClaimMetric(
        _final_difference, ("reference", "direction"),
        lambda c: f"final return of {c.condition} minus {c.reference}", "direction", full_length=True,
        whole_run=_always),
    "final_ratio": ClaimMetric(
        _final_ratio, ("reference", "thesis_value"),
        lambda c: f"final return of {c.condition} / {c.reference}", "number", full_length=True, whole_run=_always),
    "above_best_run": ClaimMetric(
        _above_best_run, ("reference", "direction"),
        lambda c: f"final return of {c.condition} minus the best final return of {c.reference}'s runs (P_pt)",
        "direction", full_length=True, whole_run=_always),
    "reach_ratio": ClaimMetric(
        _reach_ratio, ("reference", "episodes", "thesis_value"),
        lambda c: f"episodes for the mean return of {c.condition} to reach {c.reference}'s at episode {c.episodes}, "
                  f"in units of {c.episodes} episodes", "episodes", full_length=True, unit=lambda c: c.episodes),
    "change_difference": ClaimMetric(
        _change_difference, ("reference", "direction"),
        lambda c: f"mean change of a run's return from one episode to the next{_from(c)}, {c.condition} minus "
                  f"{c.reference}", "direction", full_length=True, whole_run=_always),
    "episodes_ahead": ClaimMetric(
        _episodes_ahead, ("reference", "episodes", "thesis_value"),
        lambda c: f"episodes by which the best-so-far mean return of {c.condition}, from episode {c.episodes} on, "
                  f"lies to the left of {c.reference}'s (median)", "number", full_length=True, whole_run=_always),
    "reduction": ClaimMetric(
        _reduction, ("reference", "episodes", "thesis_value"),
        lambda c: f"share by which the cost of {c.condition} at episode {c.episodes} is below {c.reference}'s at "
                  "its first", "number", full_length=True, share=True, reference_episodes=False),
    "best_run": ClaimMetric(
        _best_run, ("thesis_value",), lambda c: f"the best final return among {c.condition}'s runs", "number",
        full_length=True, whole_run=_always),
    "success_fraction": ClaimMetric(
        _success_fraction, ("threshold", "thesis_value"),
        lambda c: f"share of {c.condition}'s runs whose final return reaches {_threshold(c)}", "number",
        full_length=True, whole_run=_always, share=True),
    "metric_ratio": ClaimMetric(
        _metric_ratio, ("reference", "measure", "thesis_value"),
        lambda c: f"mean {c.measure} of {c.condition} / {c.reference} over finished evaluation episodes", "number",
        full_length=True, whole_run=_always),
}

#: What each kind says when our number lies below or above the thesis's.
WAYS = {"episodes": ("faster", "slower"), "crossing": ("earlier", "later"), "number": ("lower", "higher")}


# --- verdicts ---------------------------------------------------------------------------------


def number_verdict(kind: str, ours: float, low: float, high: float, thesis: float) -> str:
    """The rule for a number (module notes). A number of episodes, or a crossing, that never came
    within the episodes run (NaN) is slower, or later, than the thesis's; another NaN is not
    measurable."""
    below, above = WAYS[kind]
    if math.isnan(ours):
        return f"{above} than the thesis" if kind in ("episodes", "crossing") else "not measurable"
    if low <= thesis <= high or abs(ours - thesis) <= TOLERANCE * abs(thesis):
        return "agrees"
    return f"{below if ours < thesis else above} than the thesis"


def direction_verdict(low: float, high: float, thesis_direction: str) -> str:
    """The rule for a direction (module notes), on the interval of the difference."""
    if math.isnan(low) or math.isnan(high):
        return "not measurable"
    if low <= 0 <= high:
        return "inconclusive"
    return "agrees" if (low > 0) == (thesis_direction == "higher") else "disagrees"


def not_judged(claim: Claim, m: Measured) -> str | None:
    """Why the claim cannot be judged on this study, if it cannot: it is about people and the
    participants are simulated, or it cannot be measured here (:func:`unmeasurable`)."""
    if not m.live and claim.about == "people":
        return "needs live participants"
    return unmeasurable(claim, m)


def unmeasurable(claim: Claim, m: Measured) -> str | None:
    """Why the study cannot measure the claim's number, if it cannot: a condition it names has
    no episodes; fewer episodes were run than it names; at the quick scale, its return needs
    episodes as long as the protocol's, or it depends on where the shortened runs end."""
    metric = METRICS[claim.metric]
    conditions = [c for c in (claim.condition, claim.reference) if c is not None]
    if any(c not in m.runs for c in conditions):
        return "not measurable"
    counted = conditions if metric.reference_episodes else [claim.condition]
    if claim.episodes is not None and claim.episodes > min(m.runs[c].shape[1] for c in counted):
        return "not judged at --scale quick" if m.quick else "not measurable"
    if m.quick and ((metric.full_length and m.shortened) or metric.whole_run(claim)):
        return "not judged at --scale quick"
    return None


def never_within(claim: Claim, m: Measured, ours: float) -> str | None:
    """A number of episodes, or a crossing, that never came within fewer episodes than the
    thesis's number cannot be called slower or later."""
    metric = METRICS[claim.metric]
    run = min(m.runs[c].shape[1] for c in (claim.condition, claim.reference) if c is not None)
    if metric.kind in ("episodes", "crossing") and math.isnan(ours) and claim.thesis_value * metric.unit(claim) > run:
        return "not judged at --scale quick" if m.quick else "not measurable"
    return None


def evaluate(claim: Claim, measured: Measured) -> dict:
    """One row of the claims table: the thesis's words and number, ours with its 95% interval,
    and the verdict (module notes), with how it counts in a summary."""
    metric = METRICS[claim.metric]
    ours = low = high = math.nan
    verdict = not_judged(claim, measured)
    if unmeasurable(claim, measured) is None:  # a claim about people gets our number for reference
        ours = float(metric.measure(claim, View(measured)))
        sample = metric.measure(claim, resampled(measured, claim))
        sample = sample[np.isfinite(sample)]
        if len(sample) >= RESAMPLES // 2:  # the interval of the resamples that have the number
            low, high = (float(x) for x in np.percentile(sample, [2.5, 97.5]))
        verdict = verdict or never_within(claim, measured, ours)
    if verdict is None and metric.kind == "direction":
        verdict = direction_verdict(low, high, claim.direction)
    elif verdict is None:
        verdict = number_verdict(metric.kind, ours, low, high, claim.thesis_value)
    thesis = claim.direction if claim.thesis_value is None else claim.thesis_value
    return {"text": claim.text, "metric": metric.describe(claim), "thesis": thesis, "ours": ours, "low": low,
            "high": high, "verdict": verdict, "summary": SUMMARY[verdict],
            "participants": "live" if measured.live else "simulated", "about": claim.about, "share": metric.share}


def summary_counts(rows: list[dict]) -> dict[str, int]:
    """How many claims of each summary class (:data:`CLASSES`) the rows of :func:`evaluate` hold."""
    return {kind: sum(row["summary"] == kind for row in rows) for kind in CLASSES}
