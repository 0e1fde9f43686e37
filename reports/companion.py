"""A figure's claims judged a second time, on a companion study: the same protocol's participant
conditions rerun with other simulated participants (the human-like teachers and operators), as a
column beside the figure's own simulated teachers and the thesis.

The companion reruns only the conditions in which participants take part; its autonomous
conditions (SARSA(λ), policy search) would be the same learners with the same seeds, so a claim
that compares with one reads that condition's runs from the figure's own study. Each judged
number also gets its prediction error, ours minus the thesis's, and the column says whether the
companion was calibrated on this figure (its numbers are then a fit, not a prediction).

A claim about people (their own teaching or operating, ``about = "people"``) is judged there too,
unlike on the figure's own simulated participants: the companion's participants are stand-ins
for people, built and calibrated so that such claims can be predicted.
"""

from __future__ import annotations

import dataclasses
import math

import pandas as pd

from reports.build import Study
from reports.claims import Measured, evaluate


@dataclasses.dataclass(frozen=True)
class Companion:
    """The companion studies of a chapter.

    Attributes
    ----------
    label : str
        The column's heading on the chapter page.
    studies : dict
        A figure's study name -> its companion's study name (``protocols/<name>.toml``).
    calibrated_on : str
        The figure study whose thesis numbers the companion's participants were calibrated on.
    """

    label: str
    studies: dict[str, str]
    calibrated_on: str


def merged(figure: Study, companion: Study) -> Measured:
    """What the figure's claims are judged against: the companion's runs, and the figure's own
    for its autonomous conditions (a participant condition the companion does not run has no
    runs: its claims are not measurable there)."""
    own = companion.recorded()
    autonomous = {c.id for c in figure.protocol.conditions if c.autonomous} - set(own["condition"])
    borrowed = figure.recorded()
    borrowed = borrowed[borrowed["condition"].isin(autonomous)]
    return dataclasses.replace(companion.measured(), episodes=pd.concat([own, borrowed], ignore_index=True))


def companion_claims(figure: Study, companion: Study, calibration: bool) -> list[dict]:
    """The figure's claims judged on the companion (:func:`reports.claims.evaluate`'s rows), each
    with ``error``, ours minus the thesis's number (NaN where either is missing), and whether it
    is the calibration's own figure."""
    measured = merged(figure, companion)
    rows = []
    for claim in figure.protocol.analysis.claims:
        row = evaluate(claim.model_copy(update={"about": "agents"}), measured) | {"about": claim.about}
        thesis = claim.thesis_value
        row["error"] = row["ours"] - thesis if thesis is not None and not math.isnan(row["ours"]) else math.nan
        row["calibration"] = calibration
        rows.append(row)
    return rows
