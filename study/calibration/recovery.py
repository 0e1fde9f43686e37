"""Parameter recovery: simulated teachers of known parameters at the keyboard, then calibrated.

Each parameter set is one participant of a live study: a
:class:`~study.live.scripted.TeacherScript` drives their session through pygame's event queue,
as the live tests' scripted participants do, tapping LEFT and RIGHT wherever the corrective
teacher of that set corrects. The study file then goes through ``study calibrate``, and each
fitted parameter is set beside the true one.

The task is Mountain Car taught by COACH: its episodes last up to 1,000 steps (33 s) and the
oracle's push changes sign at every half swing, so the corrections' signs say when they were
caused. On Cart-Pole an untaught agent drops the pole within about 35 steps (0.7 s), shorter
than a person's delay, and its oracle pushes one way the whole time: 30 such episodes gave 77
corrections, and a delay median of 0.13 s [0.02, 0.24] for a true 0.45 s.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from study.calibration.calibrate import Calibration
from study.credit import delay_spec
from study.participants.teachers import TeacherModel

#: The parameter sets, one per participant, as the true values of the fitted parameters:
#: different delays, rates, mistakes, decays and refractory times, and horizons of 0, 0.2 and 0.4 s.
SETS = {
    "sub-01": {"feedback_probability": 0.5, "feedback_decay": 0.95, "mistake_probability": 0.05, "delay_median_s": 0.3,
               "delay_sigma": 0.25, "min_interval_s": 0.1, "anticipation_s": 0.0},
    "sub-02": {"feedback_probability": 0.3, "feedback_decay": 0.98, "mistake_probability": 0.15, "delay_median_s": 0.45,
               "delay_sigma": 0.35, "min_interval_s": 0.16, "anticipation_s": 0.2},
    "sub-03": {"feedback_probability": 0.7, "feedback_decay": 0.9, "mistake_probability": 0.02, "delay_median_s": 0.2,
               "delay_sigma": 0.2, "min_interval_s": 0.2, "anticipation_s": 0.4},
}
SEED = 1301

PROTOCOL = '''# Parameter recovery (study/calibration/recovery.py): COACH on Mountain Car, taught at the
# keyboard by simulated teachers of known parameters.

[study]
name = "recovery"
title = "Parameter recovery of study calibrate"
seed = {seed}
description = "Simulated corrective teachers of known parameters tap LEFT and RIGHT in live sessions."

[task]
name = "mountaincar"
max_steps = {max_steps}

[[conditions]]
id = "coach"
label = "COACH"
learner = "coach"
instructions = "Press RIGHT when the car should push more to the right, LEFT when more to the left."

[[stages]]
kind = "teaching"
runs = 1
episodes = {episodes}

[participants]
simulated = {participants}
'''


def record(folder: Path, episodes: int, max_steps: int, sets: dict[str, dict[str, float]] = SETS,
           seed: int = SEED) -> Path:
    """Record one unpaced live session per parameter set in ``folder``; returns the study file."""
    from study.live.scripted import ScriptedParticipant, TeacherScript
    from study.live.session import SessionOptions, run_session
    from study.protocol.files import load

    folder.mkdir(parents=True, exist_ok=True)
    (folder / "roster").mkdir(exist_ok=True)
    (folder / "roster" / "participants.tsv").write_text(
        "participant_id\tage\toccupation\tgroup\n" + "".join(f"{p}\t30\tsimulated teacher\tA\n" for p in sets))
    protocol = folder / "recovery.toml"
    protocol.write_text(PROTOCOL.format(seed=seed, max_steps=max_steps, episodes=episodes, participants=len(sets)))
    task = load(protocol).protocol.task.make()
    for index, (participant, values) in enumerate(sets.items()):
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index,)))
        driver = ScriptedParticipant(TeacherScript(teacher(values), task, rng))
        result = run_session(protocol, participant, folder / "out", folder / "roster",
                             SessionOptions(pace=False, driver=driver, log=lambda message: None))
    return result.path


def teacher(values: dict[str, float]) -> TeacherModel:
    """The simulated teacher of a set's true values."""
    fields = {k: v for k, v in values.items() if not k.startswith("delay_")}
    delay = delay_spec("lognormal", median=values["delay_median_s"], sigma=values["delay_sigma"])
    return TeacherModel(**fields, delay=delay)


def comparison(calibration: Calibration, sets: dict[str, dict[str, float]] = SETS) -> pd.DataFrame:
    """Long format, one row per set and parameter (and ``lead_s``, the delay's median less the
    horizon): ``participant``, ``parameter``, ``true``,
    ``fitted``, ``low``, ``high``, ``inside`` (the true value in the 95% interval), and the fit's
    ``corrections`` and ``episodes``."""
    rows = []
    for fit in calibration.fits:
        values = sets[fit.participant]
        fitted = fit.estimates | {"lead_s": fit.lead_s}
        intervals = fit.intervals | {"lead_s": fit.lead_interval_s}
        for name, true in (values | {"lead_s": values["delay_median_s"] - values["anticipation_s"]}).items():
            low, high = intervals[name]
            rows.append({"participant": fit.participant, "parameter": name, "true": true,
                         "fitted": fitted[name], "low": low, "high": high,
                         "inside": low - 1e-9 <= true <= high + 1e-9, "corrections": fit.corrections,
                         "episodes": fit.episodes, "period": fit.period})
    return pd.DataFrame(rows)


def markdown(table: pd.DataFrame) -> str:
    """The recovery table, one row per parameter, one column per set: true → fitted [interval]."""
    sets = list(dict.fromkeys(table["participant"]))
    first = table.drop_duplicates("participant").set_index("participant")
    header = "| parameter | " + " | ".join(
        f"{p} ({first.loc[p, 'corrections']} corrections, {first.loc[p, 'episodes']} episodes)" for p in sets) + " |"
    lines = [header, "|---|" + "---|" * len(sets)]
    for name, rows in table.groupby("parameter", sort=False):
        cells = [f"{r.true:.3g} → **{r.fitted:.3g}** [{r.low:.3g}, {r.high:.3g}]{'' if r.inside else ' ✗'}"
                 for r in rows.set_index("participant").loc[sets].itertuples()]
        lines.append(f"| `{name}` | " + " | ".join(cells) + " |")
    inside = int(table["inside"].sum())
    lines.append("")
    lines.append(f"true → **fitted** [95% interval]; ✗ marks a true value outside its interval ({inside} of "
                 f"{len(table)} inside).")
    return "\n".join(lines)
