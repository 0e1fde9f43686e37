"""The calibration's files: a profile per participant and the population, in TOML.

A profile's ``[teacher]`` table is a protocol's ``[participants.teacher]``, exactly; its
``[intervals]`` give each fitted parameter's 95% interval and ``[fit]`` where the fit comes from.
The population file gives, per fitted parameter, its distribution between participants
(:mod:`study.calibration.population`), and under ``[fixed]`` the TeacherModel fields the fit
does not estimate, at the values it assumed.

Every file written here says :data:`MADE_BY` on its first line; a file in the way that does not
is never overwritten, and each file is written whole or not at all (a temporary file, then a
rename).
"""

from __future__ import annotations

import json
from pathlib import Path

from study.calibration.fit import ParticipantFit
from study.errors import StudyError
from study.filesystem import write_atomically

#: What the first line of every file we write says (after "# " in TOML, "<!-- " in HTML).
MADE_BY = "made by `study calibrate` (coach-study)"
MARKER = f"# {MADE_BY}"
#: The TeacherModel fields the fit does not estimate, at the values it assumes: no alternation
#: cap beyond the refractory time, and the anticipation's prediction without error (its error
#: would look like mistakes, η).
UNFITTED = {"min_alternation_s": 0.0, "prediction_spread": 0.0}


class OutputError(StudyError, RuntimeError):
    """An output file that is not ours stands in the way."""


def check_ours(paths: list[Path]) -> None:
    """Refuse, before anything is written, to replace a file that ``study calibrate`` did not make."""
    for path in paths:
        if path.is_dir() or (path.exists() and MADE_BY not in _first_line(path)):
            raise OutputError(f"{path} exists and was not made by `study calibrate`; move it away or choose "
                              "another --out")


def _first_line(path: Path) -> str:
    try:
        with open(path, encoding="utf-8", errors="replace") as file:
            return file.readline()
    except OSError:
        return ""


def write_ours(path: Path, text: str) -> None:
    """Write one of our files (``text``'s first line says :data:`MADE_BY`), whole or not at all."""
    check_ours([path])
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomically(path, text)


def value(v) -> str:
    """A TOML value: floats always with a point or an exponent (TeacherModel's fields are strict floats)."""
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, int):
        return str(v)
    if isinstance(v, (tuple, list)):
        return "[" + ", ".join(value(x) for x in v) + "]"
    return repr(float(round(float(v), 6)))


def table(name: str, entries: dict) -> str:
    return f"[{name}]\n" + "".join(f"{key} = {value(v)}\n" for key, v in entries.items())


def profile_text(fit: ParticipantFit, provenance: dict) -> str:
    """A participant's profile file (module notes)."""
    header = (f"{MARKER}: the teacher model of {fit.participant}, fitted to their live corrective sessions.\n"
              "# Use it as a protocol's [participants.teacher]. Times are in seconds, known to one control\n"
              f"# period ({fit.period:.4g} s). Intervals are 95%: a bootstrap over episodes, the horizon\n"
              "# chosen again in each replicate.\n")
    fitted = {"participant": fit.participant, "episodes": fit.episodes, "corrections": fit.corrections,
              "live_seconds": fit.seconds, "corrections_per_s": fit.corrections / fit.seconds,
              "control_period_s": fit.period, "lead_s": fit.lead_s, "lead_interval_s": fit.lead_interval_s} | provenance
    return "\n".join([header, table("teacher", fit.teacher()), table("intervals", fit.intervals), table("fit", fitted)])


def population_text(fits: list[ParticipantFit], distributions: dict[str, dict], provenance: dict) -> str:
    """The population file (module notes)."""
    lone = len(fits) == 1
    header = (f"{MARKER}: the population of teachers of {len(fits)} participant{'s' * (not lone)}.\n"
              + ("# One participant: every parameter is fixed at their estimate; fit more for a spread.\n" if lone else
                 "# Each parameter's spread between participants beyond its estimates' error; 'fixed' where\n"
                 "# none is left.\n"))
    tables = [header, table("population", {"participants": [f.participant for f in fits]} | provenance),
              table("fixed", UNFITTED)]
    tables += [table(f"parameters.{name}", spec) for name, spec in distributions.items()]
    return "\n".join(tables)
