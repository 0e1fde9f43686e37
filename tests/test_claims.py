"""The claims' metrics on hand-made curves, worked out by hand, and every outcome of every verdict
rule, the old lenient cases among them."""

import math

import numpy as np
import pandas as pd
import pytest

from reports.claims import (
    METRICS,
    SUMMARY,
    Measured,
    View,
    direction_verdict,
    evaluate,
    never_within,
    not_judged,
    number_verdict,
)
from study.protocol.schema import Claim

# Two runs of "a" (the second half the first) and two of "b", 6 episodes each.
A = [10, 20, 40, 80, 90, 100]
B = [30, 30, 30, 35, 35, 35]


def frame(runs):
    """The long episode table of {condition: [[run 1's returns], [run 2's], ...]}, episodes from 1."""
    return pd.DataFrame([{"condition": c, "participant": f"p{r}", "run": 0, "episode": e + 1, "episode_return": v}
                         for c, returns in runs.items() for r, values in enumerate(returns) for e, v in enumerate(values)])


def measured(**options):
    runs = {"a": [A, [v / 2 for v in A]], "b": [B, B]}
    return Measured(frame(runs), final_window=2, criterion=0.95, baseline=0.0, **options)


def claim(**fields):
    return Claim(text="claim", condition="a", **fields)


def ours(**fields):
    return float(METRICS[fields["metric"]].measure(claim(**fields), View(measured())))


# --- each metric, by hand (the mean curve of "a" is 0.75 × A) --------------------------------


def test_the_metrics_by_hand():
    mean_a = [0.75 * v for v in A]  # 7.5, 15, 30, 60, 67.5, 75
    assert ours(metric="criterion_episodes", thesis_value=1) == 6  # final 71.25; 95% of it is 67.7: episode 6
    assert ours(metric="criterion_ratio", reference="b", thesis_value=1) == 6 / 4  # b: 95% of 35 first at episode 4
    assert ours(metric="first_episode_at_least", threshold=50, thesis_value=1) == 4
    assert ours(metric="mean_difference", reference="b", episodes=3, direction="higher") == pytest.approx(
        np.mean(mean_a[:3]) - 30)
    assert ours(metric="first_episode_above", reference="b", thesis_value=1) == 3  # 30 >= 30
    assert ours(metric="ratio_at_episode", reference="b", episodes=4, thesis_value=1) == pytest.approx(60 / 35)
    assert ours(metric="value_at_episode", episodes=2, thesis_value=1) == 15
    assert ours(metric="value_at_episode", thesis_value=1) == pytest.approx(71.25)  # the final value
    assert ours(metric="improvement", reference="b", direction="higher") == pytest.approx((71.25 - 7.5) - (35 - 30))
    assert ours(metric="success_fraction", threshold=60, thesis_value=1) == 0.5  # run finals 95 and 47.5
    assert ours(metric="final_difference", reference="b", direction="higher") == pytest.approx(71.25 - 35)
    assert ours(metric="final_ratio", reference="b", thesis_value=1) == pytest.approx(71.25 / 35)
    # b's runs both end at 35; a's best run ends at 95, its mean at 71.25
    assert ours(metric="above_best_run", reference="b", direction="higher") == pytest.approx(71.25 - 35)
    below = Claim(text="claim", condition="b", metric="above_best_run", reference="a", direction="lower")
    assert float(METRICS["above_best_run"].measure(below, View(measured()))) == pytest.approx(35 - 95)


def test_the_chapter_4_metrics_by_hand():
    assert ours(metric="reach_ratio", reference="b", episodes=2, thesis_value=7) == 1.5  # b's 30 at episode 3 of a
    assert ours(metric="best_run", thesis_value=1) == 95  # the run finals are 95 and 47.5
    assert ours(metric="reduction", reference="b", episodes=2, thesis_value=0.5) == pytest.approx(1 - 15 / 30)
    # against a reference of one episode: only its first counts
    once = Measured(frame({"a": [A], "b": [[40]]}), final_window=1)
    row = evaluate(claim(metric="reduction", reference="b", episodes=4, thesis_value=-1.0), once)
    assert row["ours"] == pytest.approx(1 - 80 / 40) and row["verdict"] == "agrees"
    # episode-to-episode changes: A's are 10, 20, 40, 10, 10 (mean 18), half A's 9; B's 0, 0, 5, 0, 0 (1)
    assert ours(metric="change_difference", reference="b", direction="lower") == pytest.approx(13.5 - 1)
    assert ours(metric="change_difference", reference="b", episodes=4, direction="lower") == pytest.approx(7.5 - 0)
    never = Claim(text="claim", condition="b", metric="reach_ratio", reference="a", episodes=4, thesis_value=7)
    assert math.isnan(float(METRICS["reach_ratio"].measure(never, View(measured()))))  # b never reaches 60


def test_episodes_ahead_is_the_shift_between_two_curves():
    shifted = A[2:] + [100, 100]  # A two episodes earlier: 40, 80, 90, 100, 100, 100
    m = Measured(frame({"a": [shifted], "b": [A]}), final_window=2)
    ahead = claim(metric="episodes_ahead", reference="b", episodes=1, thesis_value=2)
    # A reaches 40, 80, 90, 100 two episodes later; the last two 100s are reached one and no episode later
    assert float(METRICS["episodes_ahead"].measure(ahead, View(m))) == 2  # the median of 2, 2, 2, 2, 1, 0
    beyond = Measured(frame({"a": [[200] * 6], "b": [A]}), final_window=2)
    assert math.isnan(float(METRICS["episodes_ahead"].measure(ahead, View(beyond))))
    assert evaluate(ahead, beyond)["verdict"] == "not measurable"


def test_a_ratio_of_episodes_never_reached_is_slower_only_when_the_run_could_have_reached_the_thesis():
    # b never reaches a's 60 at episode 4
    never = Claim(text="claim", condition="b", metric="reach_ratio", reference="a", episodes=4, thesis_value=1.5)
    assert evaluate(never, measured())["verdict"] == "slower than the thesis"  # 1.5 × 4 episodes fit in 6
    beyond = Claim(text="claim", condition="b", metric="reach_ratio", reference="a", episodes=4, thesis_value=7)
    assert evaluate(beyond, measured())["verdict"] == "not measurable"  # 28 episodes do not


def test_a_measure_of_evaluation_episodes_counts_finished_episodes_only():
    rows = [("a", "p0", 0, 10.0, 1), ("a", "p0", 1, 99.0, 0), ("a", "p1", 0, 20.0, 1),
            ("b", "p0", 0, 40.0, 1), ("b", "p1", 0, 60.0, 1)]
    metrics = pd.DataFrame([{"condition": c, "participant": p, "run": 0, "episode": e, "name": n, "value": v}
                            for c, p, e, t, s in rows for n, v in (("time", t), ("scored", s))])
    m = Measured(frame({"a": [A, A], "b": [B, B]}), 2, metrics=metrics, finished="scored")
    row = evaluate(claim(metric="metric_ratio", reference="b", measure="time", thesis_value=0.3), m)
    assert row["ours"] == pytest.approx(15 / 50)  # the capped 99 s is not averaged in
    assert row["verdict"] == "agrees"


def test_a_ratio_of_measures_that_are_not_positive_is_not_measurable():
    metrics = pd.DataFrame([{"condition": c, "participant": "p0", "run": 0, "episode": 0, "name": "d", "value": v}
                            for c, v in (("a", -3.0), ("b", -1.0))])
    row = evaluate(claim(metric="metric_ratio", reference="b", measure="d", thesis_value=0.5),
                   Measured(frame({"a": [A], "b": [B]}), 2, metrics=metrics))
    assert math.isnan(row["ours"]) and row["verdict"] == "not measurable"


# --- the rule for a number, every outcome ---------------------------------------------------


@pytest.mark.parametrize("kind, ours, low, high, thesis, verdict", [
    ("episodes", 2, 1, 3, 25, "faster than the thesis"),  # the old lenient case: 2 vs 25 was "agrees"
    ("episodes", 40, 35, 45, 25, "slower than the thesis"),
    ("episodes", 22, 21, 23, 25, "agrees"),  # within 20% of 25, though outside the interval
    ("episodes", 10, 5, 30, 25, "agrees"),  # in the interval
    ("episodes", math.nan, math.nan, math.nan, 25, "slower than the thesis"),  # never, within the episodes run
    ("crossing", 2, 2, 3, 8, "earlier than the thesis"),  # teleoperation's "2 vs 8" with the same rule as COACH's
    ("crossing", 12, 11, 13, 8, "later than the thesis"),
    ("crossing", math.nan, math.nan, math.nan, 8, "later than the thesis"),
    ("crossing", 8, 7, 9, 8, "agrees"),
    ("number", 1.36, 1.00, 1.45, 1.2, "agrees"),  # the old case 1.36 [1.00, 1.45]: 1.2 lies in the interval
    ("number", 1.36, 1.30, 1.45, 1.1, "higher than the thesis"),
    ("number", 0.55, 0.40, 0.70, 2.0, "lower than the thesis"),  # averaged H: faster, not "2× slower"
    ("number", math.nan, math.nan, math.nan, 2.0, "not measurable"),
])
def test_the_rule_for_a_number(kind, ours, low, high, thesis, verdict):
    assert number_verdict(kind, ours, low, high, thesis) == verdict
    assert verdict in SUMMARY


@pytest.mark.parametrize("low, high, thesis, verdict", [
    (0.5, 2.0, "higher", "agrees"), (-2.0, -0.5, "lower", "agrees"),
    (0.5, 2.0, "lower", "disagrees"), (-2.0, -0.5, "higher", "disagrees"),
    (-0.5, 2.0, "higher", "inconclusive"), (-0.5, 2.0, "lower", "inconclusive"),
    (math.nan, math.nan, "higher", "not measurable"),
])
def test_the_rule_for_a_direction(low, high, thesis, verdict):
    assert direction_verdict(low, high, thesis) == verdict


def test_how_verdicts_count_in_a_summary():
    assert {v: SUMMARY[v] for v in ("agrees", "faster than the thesis", "later than the thesis", "inconclusive",
                                    "needs live participants")} == {
        "agrees": "agrees", "faster than the thesis": "faster", "later than the thesis": "disagrees",
        "inconclusive": "inconclusive", "needs live participants": "not judged"}


# --- what cannot be judged ------------------------------------------------------------------


def test_a_claim_about_people_needs_live_participants_and_shows_the_simulated_number():
    c = claim(metric="criterion_episodes", thesis_value=25, about="people")
    assert not_judged(c, measured()) == "needs live participants"
    row = evaluate(c, measured())
    assert row["verdict"] == "needs live participants" and row["ours"] == 6 and row["participants"] == "simulated"
    live = evaluate(c, measured(live=True))
    assert live["verdict"] == "faster than the thesis" and live["participants"] == "live"


def test_at_the_quick_scale_what_it_cannot_test_is_not_judged_never_disagrees():
    quick = measured(quick=True, shortened=True)
    # episodes beyond those run, returns of shortened episodes, and what depends on the runs' end:
    for c in (claim(metric="mean_difference", reference="b", episodes=60, direction="lower"),
              claim(metric="mean_difference", reference="b", episodes=3, direction="higher"),
              claim(metric="first_episode_at_least", threshold=4500, thesis_value=25),
              claim(metric="first_episode_above", reference="b", thesis_value=3),
              claim(metric="ratio_at_episode", reference="b", episodes=4, thesis_value=4),
              claim(metric="value_at_episode", thesis_value=220),
              claim(metric="success_fraction", threshold=60, thesis_value=1.0),
              claim(metric="criterion_episodes", thesis_value=25),
              claim(metric="criterion_ratio", reference="b", thesis_value=1.2),
              claim(metric="improvement", reference="b", direction="higher"),
              claim(metric="final_difference", reference="b", direction="higher"),
              claim(metric="final_ratio", reference="b", thesis_value=2),
              claim(metric="above_best_run", reference="b", direction="higher"),
              claim(metric="change_difference", reference="b", direction="lower"),
              claim(metric="episodes_ahead", reference="b", episodes=1, thesis_value=2),
              claim(metric="best_run", thesis_value=90),
              claim(metric="reach_ratio", reference="b", episodes=2, thesis_value=1.5),
              claim(metric="reduction", reference="b", episodes=2, thesis_value=0.5)):
        assert evaluate(c, quick)["verdict"] == "not judged at --scale quick", c
    # episodes as long as the protocol's: the first episodes can be compared, the end cannot
    long = measured(quick=True)
    assert evaluate(claim(metric="mean_difference", reference="b", episodes=3, direction="higher"), long)["verdict"] \
        == "disagrees"  # 17.5 - 30 over episodes 1-3
    assert evaluate(claim(metric="value_at_episode", episodes=2, thesis_value=15), long)["verdict"] == "agrees"
    assert evaluate(claim(metric="criterion_episodes", thesis_value=25), long)["verdict"] == "not judged at --scale quick"
    # a criterion never reached within fewer episodes than the thesis's number
    flat = Measured(frame({"a": [[0, 0, 0, 0, 0, 1]], "b": [B]}), 2, quick=True)
    c = claim(metric="first_episode_above", reference="b", thesis_value=8)
    assert never_within(c, flat, math.nan) == "not judged at --scale quick"
    assert evaluate(c, flat)["verdict"] == "not judged at --scale quick"
    full = measured()
    assert evaluate(claim(metric="mean_difference", reference="b", episodes=60, direction="lower"), full)["verdict"] \
        == "not measurable"


def test_a_condition_not_recorded_is_not_measurable():
    row = evaluate(claim(metric="criterion_ratio", reference="sarsa", thesis_value=2), measured())
    assert math.isnan(row["ours"]) and row["verdict"] == "not measurable"


def test_a_number_comes_with_its_interval_over_resampled_runs():
    row = evaluate(claim(metric="value_at_episode", episodes=2, thesis_value=15), measured())
    # "a"'s two runs give 20 and 10 at episode 2: a resample's mean is 10, 15 or 20.
    assert row["ours"] == 15 and row["low"] == 10 and row["high"] == 20 and row["verdict"] == "agrees"
    row = evaluate(claim(metric="mean_difference", reference="b", episodes=6, direction="higher"), measured())
    # 42.5 - 32.5 = 10; the resamples of "a" are (A, A), (A, A/2) and (A/2, A/2): 24.2, 10 and -4.2.
    assert row["ours"] == pytest.approx(10) and row["low"] == pytest.approx(-25 / 6) and row["high"] == pytest.approx(145 / 6)
    assert row["verdict"] == "inconclusive"
