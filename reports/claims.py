"""The thesis's claims beside this study's numbers.

A claim names a metric (see :class:`study.protocol.Claim`); this module computes it from the
learning curves and the criterion summary and says whether our number points the same way.
The verdict is a plain comparison, never a reason to change a number.
"""

from __future__ import annotations

import math

import pandas as pd

from study.protocol import Claim


def evaluate(claim: Claim, curves: pd.DataFrame, summary: pd.DataFrame) -> dict:
    """One row of the claims table: the thesis's words and number, ours, and a verdict."""
    ours, verdict = METRICS[claim.metric](claim, curves, summary)
    thesis = claim.direction if claim.thesis_value is None else f"{claim.thesis_value:g}"
    return {"text": claim.text, "metric": describe(claim), "thesis": thesis, "ours": ours, "verdict": verdict}


def describe(claim: Claim) -> str:
    if claim.metric == "criterion_episodes":
        return f"episodes for the mean return of {claim.condition} to reach the criterion"
    if claim.metric == "criterion_ratio":
        return f"episodes to criterion, {claim.condition} / {claim.reference}"
    if claim.metric == "first_episode_at_least":
        return f"first episode where the mean return of {claim.condition} reaches {claim.threshold:g}"
    return f"mean return of {claim.condition} minus {claim.reference}, episodes 1-{claim.episodes}"


def _criterion_episodes(claim: Claim, curves: pd.DataFrame, summary: pd.DataFrame) -> tuple[float, str]:
    episodes = float(summary.set_index("condition")["episodes"][claim.condition])
    if math.isnan(episodes):
        return episodes, "disagrees: never reached"
    return episodes, "agrees: as fast or faster" if episodes <= claim.thesis_value else "disagrees: slower"


def _criterion_ratio(claim: Claim, curves: pd.DataFrame, summary: pd.DataFrame) -> tuple[float, str]:
    episodes = summary.set_index("condition")["episodes"]
    ratio = episodes[claim.condition] / episodes[claim.reference]
    if math.isnan(ratio):
        return ratio, "not measurable: a condition never reached its criterion"
    return ratio, _same_side(ratio - 1, claim.thesis_value - 1, "slower", "faster", "as fast")


def _first_episode(claim: Claim, curves: pd.DataFrame, summary: pd.DataFrame) -> tuple[float, str]:
    curve = curves[curves["condition"] == claim.condition]
    reached = curve.loc[curve["mean"] >= claim.threshold, "episode"]
    if reached.empty:
        return math.nan, f"disagrees: not reached within {int(curve['episode'].max())} episodes"
    first = float(reached.iloc[0])
    return first, "agrees: as fast or faster" if first <= claim.thesis_value else "disagrees: slower"


def _mean_difference(claim: Claim, curves: pd.DataFrame, summary: pd.DataFrame) -> tuple[float, str]:
    wide = curves.pivot(index="episode", columns="condition", values="mean").loc[: claim.episodes]
    difference = float((wide[claim.condition] - wide[claim.reference]).mean())
    return difference, _same_side(difference, 1 if claim.direction == "higher" else -1, "higher", "lower", "equal")


def _same_side(ours: float, thesis: float, up: str, down: str, level: str) -> str:
    word = up if ours > 0 else down if ours < 0 else level
    agrees = (ours > 0) == (thesis > 0) and (ours < 0) == (thesis < 0)
    return f"{'agrees' if agrees else 'disagrees'}: {word}"


METRICS = {
    "criterion_episodes": _criterion_episodes,
    "criterion_ratio": _criterion_ratio,
    "first_episode_at_least": _first_episode,
    "mean_difference": _mean_difference,
}
