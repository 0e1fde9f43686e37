"""``study calibrate``'s job: a study file's live participants in, their fitted teachers out.

The study file is only read (:meth:`Store.open` without ``write``). Each participant's bootstrap
draws from ``SeedSequence(study seed, spawn_key=(BOOTSTRAP_KEY, participant index))``, so the same
file gives the same profiles.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from study.calibration.files import (
    check_ours,
    population_text,
    profile_text,
    write_ours,
)
from study.calibration.fit import (
    ParticipantFit,
    check_enough,
    fit_participant,
)
from study.calibration.population import fit_population
from study.calibration.sessions import (
    CalibrationError,
    LiveEpisode,
    corrective_episodes,
)
from study.calibration.sizes import BOOTSTRAP
from study.live.replay import live_sessions
from study.running.provenance import git_commit
from study.store import Store

#: The first number of the bootstrap's spawn keys, apart from any run's (participant indices).
BOOTSTRAP_KEY = 1_000_013
REPORT = "calibration.html"
POPULATION = "population.toml"


@dataclass(frozen=True)
class Calibration:
    """What a calibration fitted, and what it could not."""

    study: Path
    fits: list[ParticipantFit]
    population: dict[str, dict]
    skipped: list[str]  # one line per participant too short to fit
    provenance: dict


def default_out(path: Path) -> Path:
    """``<study>.profiles/`` beside the study file."""
    return path.with_name(f"{path.stem}.profiles")


def calibrate(path: str | Path, participants: list[str] | None = None, bootstrap: int = BOOTSTRAP) -> Calibration:
    """Fit every participant's (or the named ones') teacher model; refuses what cannot be fitted."""
    path = Path(path)
    store = Store.open(path)
    try:
        protocol, sessions = live_sessions(store, path, participants or None, "there is nobody to calibrate")
        held = list(dict.fromkeys(sessions.participant))
        task = protocol.task.make()
        indices = dict(zip(sessions.participant, sessions.participant_index))
        fits, skipped = [], []
        for participant in participants or held:
            episodes = corrective_episodes(store, protocol, participant)
            if not participants and not _enough(participant, episodes, skipped):
                continue
            rng = np.random.default_rng(np.random.SeedSequence(protocol.study.seed,
                                                               spawn_key=(BOOTSTRAP_KEY, int(indices[participant]))))
            fits.append(fit_participant(participant, episodes, task, rng, bootstrap))
        if not fits:
            raise CalibrationError(f"{path}: no participant has enough to fit: " + "; ".join(skipped))
        provenance = {"study": str(path), "protocol_sha256": store.meta()["protocol_sha256"], "bootstrap": bootstrap,
                      "commit": git_commit()}
        return Calibration(path, fits, fit_population(fits), skipped, provenance)
    finally:
        store.close()


def _enough(participant: str, episodes: list[LiveEpisode], skipped: list[str]) -> bool:
    try:
        check_enough(participant, episodes)
        return True
    except CalibrationError as short:
        skipped.append(str(short))
        return False


def output_paths(calibration: Calibration, out: Path) -> dict[str, Path]:
    """Every file a calibration writes, by what it holds."""
    return {f.participant: out / f"{f.participant}.toml" for f in calibration.fits} | {
        "population": out / POPULATION, "report": out / REPORT}


def write_profiles(calibration: Calibration, out: Path) -> dict[str, Path]:
    """Write the profiles and the population (after checking that every file in the way, the
    report's too, is ours); returns every output's path."""
    paths = output_paths(calibration, out)
    check_ours(list(paths.values()))
    for fit in calibration.fits:
        write_ours(paths[fit.participant], profile_text(fit, calibration.provenance))
    write_ours(paths["population"], population_text(calibration.fits, calibration.population, calibration.provenance))
    return paths
