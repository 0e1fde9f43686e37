"""Export a study file as a BIDS-style tree of behavioural data (BIDS 1.9.0, ``beh``).

Layout
------
::

    OUT/
      dataset_description.json   Name, BIDSVersion, DatasetType, GeneratedBy (version, protocol sha256)
      README.md                  how the tree was made: the choices below, for whoever reads it
      participants.tsv, .json    the study's participants; ``simulated`` marks sub-simNN
      sub-<label>/beh/           a participant of one session
        sub-<label>_task-<task>_acq-<condition>_run-<n>_events.tsv, .json
        sub-<label>_task-<task>_acq-<condition>_run-<n>_beh.tsv, .json
      sub-<label>/               a participant of several live sessions
        sub-<label>_sessions.tsv, .json   session_id, acq_time (the session's start), status
        ses-<n>/beh/
          sub-<label>_ses-<n>_task-<task>_acq-<condition>_run-<n>_events.tsv, .json and _beh.tsv, .json
      sourcedata/autonomous/
        task-<task>_acq-<condition>_run-<n>_events.tsv, .json and _beh.tsv, .json

Choices
-------
- The condition is the ``acq`` entity. BIDS labels hold only letters and digits, so the
  condition id loses its hyphens there (``coach-no-h`` -> ``acq-coachnoh``); the ``condition``
  column keeps it exactly.
- BIDS has no stage entity, and ``ses`` means a visit, so the stage (practice, teaching,
  evaluation) is a ``stage`` column of every table. ``run-<n>`` numbers a participant's runs
  of one condition in one session across the stages in the protocol's order: with one practice
  run and two teaching runs, ``run-1`` is the practice run and ``run-2``, ``run-3`` the teaching
  runs.
- ``ses-<n>`` is a live session: the study file labels the runs of a person's second and later
  sessions ``sub-03_ses-2`` (its ``sessions`` table says whose session and which; a label
  without a row there is read the same way). BIDS puts either all or none of a participant's
  data in session folders. A participant whose recorded runs are all of their first session
  keeps ``sub-03/beh/``; any other (two sessions, or only a later one recorded) has every run
  in ``sub-03/ses-<n>/beh/``, session 1 included, and a ``sub-03/sub-03_sessions.tsv`` with
  one row per exported session. ``participants.tsv`` lists a person once, whatever their
  sessions. A session without a recorded episode is not exported.
- Onsets are on the run's control clock, for simulated and live runs alike: episode e starts at
  onset_e = sum over earlier episodes of length × period, and lasts length × period, where the
  period is the episode's measured control period (``timing`` table) in a live run and the
  task's control period (dt / speed, the wall-clock period a live run would have) in a simulated
  one, which has no wall clock. An input event applied at control step k of episode e has
  onset_e + k × period and duration 0; its wall-clock time (seconds from the live session's
  start) is kept in ``recorded_time``. The study file stores no wall-clock start of runs or
  episodes, so wall-clock onsets cannot be rebuilt from it. It does store when each live
  session started (to the second, in UTC): ``acq_time`` in a participant's sessions.tsv, the
  zero that ``recorded_time`` counts from, also across a resumed sitting. acq_time +
  recorded_time is thus an input event's wall-clock time, which lines the control clock up
  with the wall clock. A participant of one session has no sessions.tsv (BIDS has no session
  to describe), so their session's start is not in the tree.
- ``_beh.tsv`` has one row per episode: its return, length, feedback steps and how it ended,
  then one column per task measure recorded for it (an evaluation episode's indices), n/a
  where an episode has none.
- Autonomous learners' runs belong to no participant: they go to ``sourcedata/autonomous/``
  (which BIDS tools skip) with the same tables, not into ``participants.tsv``.
- Only participants and runs with at least one recorded episode are exported.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import tempfile
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pandas as pd

from study.errors import StudyError
from study.protocol.files import ProtocolError, parse
from study.protocol.plan import AUTONOMOUS
from study.protocol.schema import Protocol
from study.roster import ID_PATTERN, Roster
from study.roster import SIDECAR as ROSTER_SIDECAR
from study.running.provenance import package_version
from study.store import Store
from tasks import control_period

BIDS_VERSION = "1.9.0"
SIMULATED_ID = re.compile(r"\Asub-sim[0-9]+\Z")  # study.protocol.plan.participant_label
SESSION_LABEL = re.compile(r"\A(sub-[A-Za-z0-9]+)_ses-([0-9]+)\Z")  # study.live.session.session_label
NA = "n/a"

#: trial_type of an input event by (device, kind), with its description.
TRIAL_TYPES = {
    ("keyboard", "down"): ("keypress", "The participant pressed a key (value: its name)."),
    ("keyboard", "up"): ("keyrelease", "The participant released a key (value: its name)."),
    ("gesture", "gesture"): ("gesture", "The gesture recogniser reported a hand gesture (value: its label)."),
    ("gamepad", "down"): ("buttonpress", "The participant pressed a gamepad button (value: the button)."),
    ("gamepad", "up"): ("buttonrelease", "The participant released a gamepad button (value: the button)."),
    ("gamepad", "axis"): ("axis", "The participant moved a gamepad axis (value: the axis)."),
    ("mouse", "down"): ("mousepress", "The participant pressed a mouse button (value: the button)."),
    ("mouse", "up"): ("mouserelease", "The participant released a mouse button (value: the button)."),
}
EPISODE = ("episode", "One episode of the task, from its first control step to its end.")

STAGE_SIDECAR = {"LongName": "Stage", "Description": "The protocol stage the run belongs to."}  # Levels: its stage
STAGES = {"practice": "Practice: the participant gets used to the task and the interface.",
          "teaching": "Teaching: the participant teaches (or operates) the agent while it learns.",
          "evaluation": "Evaluation: the policy taught in an earlier stage runs without feedback."}
CONDITION_SIDECAR = {"LongName": "Condition", "Description": "The condition's id in the protocol (the acq "
                     "entity of the file name is this id without its hyphens)."}
EPISODE_SIDECAR = {"LongName": "Episode", "Description": "Episode of the run, counted from 0 as in the study file."}

BEH_SIDECAR = {
    "episode": EPISODE_SIDECAR,
    "return": {"LongName": "Episode return", "Description": "Sum of the task's rewards over the episode."},
    "length": {"LongName": "Episode length", "Description": "Control steps the episode lasted.",
               "Units": "control steps"},
    "feedback_steps": {"LongName": "Feedback steps", "Description": "Control steps at which the participant "
                       "(or the simulated participant) gave feedback: a correction in any action dimension, "
                       "or an evaluation."},
    "terminated": {"LongName": "Terminated", "Description": "How the episode ended.",
                   "Levels": {"1": "In a terminal state of the task (e.g. the pole fell, the goal was reached).",
                              "0": "At the episode's step limit."}},
    "condition": CONDITION_SIDECAR,
    "stage": STAGE_SIDECAR,
}

EVENTS_SIDECAR = {
    "onset": {"LongName": "Onset", "Description": "Start on the run's control clock: an episode starts when "
              "the earlier episodes' control steps are over (steps × control period); an input event at the "
              "start of the control step it was applied at. See the dataset's README.", "Units": "s"},
    "duration": {"LongName": "Duration", "Description": "An episode's length × its control period; 0 for an "
                 "input event.", "Units": "s"},
    "trial_type": {"LongName": "Event type", "Description": "What happened."},  # Levels: those in the file
    "episode": EPISODE_SIDECAR,
    "step": {"LongName": "Control step", "Description": "Control step of the episode, from 0, that the input "
             "event was applied at; n/a for an episode.", "Units": "control steps"},
    "device": {"LongName": "Input device", "Description": "What the participant used: keyboard, gesture "
               "(a gesture recogniser), gamepad or mouse; n/a for an episode."},
    "value": {"LongName": "Input", "Description": "The key's name, the gesture's label, the button or the axis; "
              "n/a for an episode."},
    "recorded_time": {"LongName": "Recorded time", "Description": "time.perf_counter() when the event was "
                      "polled, in seconds from the start of the live session (its acq_time in the participant's "
                      "sessions.tsv, for a participant of several sessions); n/a for an episode.", "Units": "s"},
    "condition": CONDITION_SIDECAR,
    "stage": STAGE_SIDECAR,
}

SIMULATED_SIDECAR = {"LongName": "Simulated", "Description": "Whether the participant is a simulated one "
                     "(a teacher model of the protocol) rather than a person.",
                     "Levels": {"true": "A simulated participant (sub-simNN): no demographics.",
                                "false": "A person of the roster."}}


SESSIONS_SIDECAR = {
    "session_id": {"LongName": "Session", "Description": "The participant's live session, ses-<n> for their "
                   "n-th session; its runs are in the ses-<n> folder."},
    "acq_time": {"LongName": "Session start", "Description": "When the live session started, in UTC, to the "
                 "second: the zero of recorded_time in the session's events.tsv files (a resumed session "
                 "keeps its first start), so acq_time + recorded_time is an input event's wall-clock time. "
                 "It is the start of the session's first screen, not of its first run. n/a for a session "
                 "the study file has no start of."},
    "status": {"LongName": "Session status", "Description": "How the session had ended when the study file "
               "was exported.",
               "Levels": {"finished": "The participant went through the whole protocol.",
                          "aborted": "The session was ended early (by the experimenter or the participant, or "
                                     "when a later session found it interrupted); its completed episodes are "
                                     "recorded.",
                          "running": "The session had not ended: it was still running, or its process had "
                                     "stopped without recording an end."}},
}


class ExportError(StudyError, RuntimeError):
    """A study file that cannot be exported, or an OUT that must not be written."""


@dataclass
class ExportSummary:
    """What :func:`export_bids` wrote."""

    out: Path
    participants: list[str]
    runs: int
    autonomous_runs: int
    not_in_roster: list[str] = field(default_factory=list)
    """Persons of the study file missing from the given roster: their demographics are n/a."""
    unrecorded_runs: int = 0
    """Planned runs without a recorded episode, not exported."""
    sessions: dict[str, list[int]] = field(default_factory=dict)
    """The participants whose runs are in ``ses-<n>`` folders, and their exported sessions."""


def bids_label(text: str) -> str:
    """A BIDS label: the letters and digits of ``text`` (``coach-no-h`` -> ``coachnoh``)."""
    return re.sub(r"[^A-Za-z0-9]", "", text)


def subject_sessions(labels: list[str], sessions: pd.DataFrame) -> dict[str, tuple[str, int]]:
    """The participant and session number of each participant label of the runs table.

    Parameters
    ----------
    labels : list of str
        The runs' participant labels: ``sub-03`` (a first session, or a simulated participant),
        ``sub-03_ses-2`` (a person's second session).
    sessions : DataFrame
        The study file's sessions: ``participant, session, label``; it decides the labels it has.

    Returns
    -------
    dict
        ``{label: (participant, session)}``; a label without a session row is a first session
        unless it is ``<participant>_ses-<n>``.

    Examples
    --------
    >>> subject_sessions(["sub-03", "sub-03_ses-2"], pd.DataFrame(columns=["participant", "session", "label"]))
    {'sub-03': ('sub-03', 1), 'sub-03_ses-2': ('sub-03', 2)}
    """
    known = {label: (participant, int(number))
             for participant, number, label in sessions[["participant", "session", "label"]].itertuples(index=False)}
    places = {}
    for label in labels:
        match = SESSION_LABEL.match(label)
        places[label] = known.get(label) or ((match[1], int(match[2])) if match else (label, 1))
    return places


def acq_time(started: str | None) -> str | float:
    """A session's start (ISO 8601, as the store writes it) as a BIDS datetime in UTC,
    ``YYYY-MM-DDThh:mm:ssZ``; NaN (n/a) when unknown.

    BIDS datetimes have no UTC offsets, only the ``Z`` of UTC (without it a time is the
    reader's local time), so the start is turned to UTC. A start without an offset is taken as
    UTC, the store's.

    Examples
    --------
    >>> acq_time("2025-03-04T15:30:05+01:00")
    '2025-03-04T14:30:05Z'
    """
    if started is None or pd.isna(started):
        return np.nan
    moment = datetime.fromisoformat(started)
    if moment.tzinfo is not None:
        moment = moment.astimezone(timezone.utc)
    return moment.replace(tzinfo=None).isoformat(timespec="seconds") + "Z"


def sessions_table(participant: str, numbers: list[int], sessions: pd.DataFrame) -> pd.DataFrame:
    """The ``sub-<label>_sessions.tsv`` of a participant: one row per exported session.

    Parameters
    ----------
    participant : str
    numbers : list of int
        Their exported sessions.
    sessions : DataFrame
        The study file's sessions: ``participant, session, started, status``.

    Returns
    -------
    DataFrame
        ``session_id`` (``ses-<n>``), ``acq_time`` and ``status``: n/a for a session without a row.
    """
    mine = sessions[sessions["participant"] == participant].set_index("session")
    rows = [{"session_id": f"ses-{n}",
             "acq_time": acq_time(mine.at[n, "started"]) if n in mine.index else np.nan,
             "status": mine.at[n, "status"] if n in mine.index else np.nan} for n in sorted(numbers)]
    return pd.DataFrame(rows, columns=list(SESSIONS_SIDECAR))


def episode_clock(lengths: np.ndarray, periods: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Onsets and durations of consecutive episodes on the run's control clock.

    Parameters
    ----------
    lengths : array, shape (E,)
        Control steps of each episode.
    periods : array, shape (E,)
        Each episode's control period, in seconds.

    Returns
    -------
    onset, duration : arrays, shape (E,)
        onset_e = sum_{e' < e} lengths_e' × periods_e', duration_e = lengths_e × periods_e.
    """
    duration = np.asarray(lengths, float) * np.asarray(periods, float)
    onset = np.concatenate([[0.0], np.cumsum(duration)[:-1]]) if len(duration) else duration
    return onset, duration


def trial_type(device: str, kind: str) -> tuple[str, str]:
    """The events.tsv trial_type of a raw input event, and its description."""
    return TRIAL_TYPES.get((device, kind), (f"{device}-{kind}", f"A {kind} event of the {device}."))


def beh_table(episodes: pd.DataFrame, condition: str, stage: str, metrics: pd.DataFrame | None = None) -> pd.DataFrame:
    """One row per episode: the columns of :data:`BEH_SIDECAR` from the store's episode rows
    (``episode, episode_return, length, corrections, terminated``), then one column per task
    measure of the run's episodes (``metrics``: ``episode, name, value``), n/a where an episode
    has none."""
    table = pd.DataFrame({
        "episode": episodes["episode"].astype(int).to_numpy(),
        "return": episodes["episode_return"].astype(float).to_numpy(),
        "length": episodes["length"].astype(int).to_numpy(),
        "feedback_steps": episodes["corrections"].astype(int).to_numpy(),
        "terminated": episodes["terminated"].astype(int).to_numpy(),
        "condition": condition, "stage": stage})
    if metrics is None or metrics.empty:
        return table
    wide = metrics.pivot(index="episode", columns="name", values="value")
    wide.columns = [metric_column(name) for name in wide.columns]
    return table.join(wide, on="episode")


def metric_column(name: str) -> str:
    """The beh.tsv column of a task measure: its name, unless a standard column has it."""
    return f"metric_{name}" if name in BEH_SIDECAR else name


def metric_sidecar(name: str, task: str) -> dict:
    return {"LongName": name.replace("_", " ").capitalize(),
            "Description": f"The {task} task's measure {name!r} of the episode (its episode_metrics), "
                           "recorded for evaluation episodes; n/a for the others."}


def events_table(episodes: pd.DataFrame, events: pd.DataFrame, periods: np.ndarray, condition: str,
                 stage: str) -> pd.DataFrame:
    """The events.tsv of a run: its episodes and input events, sorted by onset.

    Parameters
    ----------
    episodes : DataFrame
        The run's episodes in order: ``episode, length``.
    events : DataFrame
        The run's input events: ``episode, step, time, device, name, kind``.
    periods : array, shape (E,)
        Each episode's control period, in seconds.

    Returns
    -------
    DataFrame
        The columns of :data:`EVENTS_SIDECAR`; an episode comes before the input events at its onset.
    """
    onset, duration = episode_clock(episodes["length"].to_numpy(), periods)
    start = dict(zip(episodes["episode"].astype(int), zip(onset, periods)))
    rows = [{"onset": o, "duration": d, "trial_type": EPISODE[0], "episode": int(e), "step": pd.NA,
             "device": NA, "value": NA, "recorded_time": np.nan, "order": 0}
            for o, d, e in zip(onset, duration, episodes["episode"])]
    for event in events.itertuples():
        if int(event.episode) not in start:
            continue  # an event of an episode that was not committed cannot happen; guard anyway
        episode_onset, period = start[int(event.episode)]
        rows.append({"onset": episode_onset + int(event.step) * period, "duration": 0.0,
                     "trial_type": trial_type(event.device, event.kind)[0], "episode": int(event.episode),
                     "step": int(event.step), "device": event.device, "value": event.name,
                     "recorded_time": float(event.time), "order": 1})
    table = pd.DataFrame(rows, columns=["onset", "duration", "trial_type", "episode", "step", "device", "value",
                                        "recorded_time", "order"])
    table = table.sort_values(["onset", "order", "recorded_time"], kind="stable").drop(columns="order")
    table["onset"] = table["onset"].astype(float).round(6)
    table["duration"] = table["duration"].astype(float).round(6)
    table["episode"] = table["episode"].astype("Int64")
    table["step"] = table["step"].astype("Int64")
    return table.assign(condition=condition, stage=stage).reset_index(drop=True)


def events_sidecar(table: pd.DataFrame, events: pd.DataFrame, stage: str) -> dict:
    """The events.json of a run: every column, and the Levels of the trial types in it."""
    levels = {EPISODE[0]: EPISODE[1]}
    for device, kind in events[["device", "kind"]].drop_duplicates().itertuples(index=False):
        name, description = trial_type(device, kind)
        levels[name] = description
    levels = {name: text for name, text in levels.items() if name in set(table["trial_type"])}
    sidecar = describe(EVENTS_SIDECAR, table, stage)
    sidecar["trial_type"]["Levels"] = levels
    return sidecar


def participants_table(ids: list[str], roster: Roster | None) -> tuple[pd.DataFrame, list[str]]:
    """participants.tsv of the study's participants, and the persons missing from the roster."""
    known = {p.participant_id: p for p in roster.rows()} if roster is not None else {}
    rows, missing = [], []
    for pid in ids:
        simulated = bool(SIMULATED_ID.match(pid))
        person = known.get(pid)
        if person is None and not simulated and roster is not None:
            missing.append(pid)
        rows.append({"participant_id": pid, "age": person.age if person else pd.NA,
                     "occupation": person.occupation if person else NA, "group": person.group if person else NA,
                     "simulated": "true" if simulated else "false"})
    table = pd.DataFrame(rows, columns=["participant_id", "age", "occupation", "group", "simulated"])
    table["age"] = table["age"].astype("Int64")
    return table, missing


def participants_sidecar(roster: Roster | None) -> dict:
    """The roster's own descriptions of its columns (the experimenter may have added Levels), plus
    ``simulated``."""
    described = dict(ROSTER_SIDECAR)
    if roster is not None and roster.sidecar.is_file():
        try:
            described |= json.loads(roster.sidecar.read_text(encoding="utf-8"))
        except (OSError, ValueError) as err:
            raise ExportError(f"{roster.sidecar}: not a readable JSON sidecar ({err})") from None
    return {column: described[column] for column in ROSTER_SIDECAR} | {"simulated": SIMULATED_SIDECAR}


def describe(columns: dict[str, dict], table: pd.DataFrame, stage: str) -> dict:
    """The sidecar entries of ``table``'s columns, the stage's Levels being the run's stage."""
    sidecar = {column: dict(columns[column]) for column in table.columns if column in columns}
    sidecar["stage"]["Levels"] = {stage: STAGES.get(stage, f"The protocol's {stage} stage.")}
    return sidecar


def write_tsv(table: pd.DataFrame, path: Path) -> None:
    """Tab-separated, missing values as ``n/a``, floats as their shortest exact repr."""
    table.to_csv(path, sep="\t", index=False, na_rep=NA, lineterminator="\n")


def write_json(data: dict, path: Path) -> None:
    path.write_text(json.dumps(data, indent=2, ensure_ascii=False) + "\n", encoding="utf-8")


def _check_out(out: Path) -> None:
    if out.exists() and not out.is_dir():
        raise ExportError(f"{out} exists and is not a folder; choose another --bids folder")
    if out.is_dir() and any(out.iterdir()):
        raise ExportError(f"{out} is not empty; the export writes only into a new or empty folder and "
                          "never overwrites: choose another --bids folder")


def _by_run(frame: pd.DataFrame) -> dict[int, pd.DataFrame]:
    return {int(run_id): rows for run_id, rows in frame.groupby("run_id", sort=False)}


def _sessions(store: Store) -> pd.DataFrame:
    """The live sessions; none in a study file from before the store had a sessions table."""
    has = store.db.execute("SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = 'sessions'").fetchone()
    if has is None:
        return pd.DataFrame(columns=["participant", "session", "label", "started", "status"])
    return store.sessions()


def _metrics(store: Store) -> pd.DataFrame:
    """The task measures of evaluation episodes: ``run_id, episode, name, value``; none in a study
    file from before the store had a metrics table."""
    has = store.db.execute("SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = 'metrics'").fetchone()
    if has is None:
        return pd.DataFrame(columns=["run_id", "episode", "name", "value"])
    return pd.read_sql_query("SELECT run_id, episode, name, value FROM metrics ORDER BY run_id, episode", store.db)


def _protocol(meta: dict[str, str], study_file: Path) -> Protocol:
    try:
        return parse(meta["protocol_text"], f"{study_file} (its recorded protocol)")
    except ProtocolError as err:
        raise ExportError(f"the protocol recorded in {study_file} does not load with this coach-study: {err}") from None


def export_bids(study_file: Path, out: Path, roster: Path | None = None) -> ExportSummary:
    """Write the study file ``study_file`` as a BIDS-style tree in ``out`` (new or empty).

    Parameters
    ----------
    study_file : Path
        A study file (``*.sqlite``).
    out : Path
        The folder of the tree; refused unless it is new or empty. The tree is built in a
        temporary folder beside it and moved into place at the end, so ``out`` never holds a
        half-written tree.
    roster : Path, optional
        A roster folder (``participants/``): its persons' demographics go into participants.tsv.

    Returns
    -------
    ExportSummary
    """
    study_file, out = Path(study_file), Path(out)
    _check_out(out)
    people = None
    if roster is not None:
        if not (Path(roster) / "participants.tsv").is_file():
            raise ExportError(f"{roster}: no participants.tsv there; give the roster's folder with --roster")
        people = Roster.load(roster)
    store = Store.open(study_file)
    try:
        meta = store.meta()
        runs = pd.read_sql_query("SELECT * FROM runs ORDER BY participant, condition, stage_index, run", store.db)
        episodes = pd.read_sql_query("SELECT * FROM episodes ORDER BY run_id, episode", store.db)
        events = store.events()
        timing = store.timing()
        metrics = _metrics(store)
        sessions = _sessions(store)
    finally:
        store.close()
    protocol = _protocol(meta, study_file)
    labels = {c.id: bids_label(c.id) for c in protocol.conditions}
    if len(set(labels.values())) != len(labels):
        raise ExportError(f"the conditions {sorted(labels)} give the same acq labels once their hyphens are "
                          f"dropped ({sorted(labels.values())}); BIDS labels hold only letters and digits")
    task = bids_label(protocol.task.name)
    nominal = control_period(protocol.task.make())
    measured = {(int(r), int(e)): float(p) for r, e, p in timing[["run_id", "episode", "period"]].itertuples(index=False)}

    recorded = runs[runs["run_id"].isin(episodes["run_id"])]
    places = subject_sessions(sorted(set(recorded["participant"]) - {AUTONOMOUS}), sessions)
    persons = sorted({subject for subject, _ in places.values()})
    for pid in persons:
        if not ID_PATTERN.match(pid):
            raise ExportError(f"{study_file}: participant {pid!r} is not a BIDS participant ID (sub-<letters and digits>)")
    shared = sorted(label for label, place in places.items() if list(places.values()).count(place) > 1)
    if shared:
        raise ExportError(f"{study_file}: the participant labels {shared} of the runs table name the same session")
    numbers: dict[str, set[int]] = {}
    for subject, session in places.values():
        numbers.setdefault(subject, set()).add(session)
    layered = {subject: sorted(held) for subject, held in sorted(numbers.items()) if held != {1}}
    table, missing = participants_table(persons, people)

    out.parent.mkdir(parents=True, exist_ok=True)
    by_run = {name: _by_run(frame) for name, frame in (("episodes", episodes), ("events", events), ("metrics", metrics))}
    building = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.partial-"))
    try:
        written = 0
        for (pid, condition), group in runs.groupby(["participant", "condition"], sort=True):
            for number, run in enumerate(group.sort_values(["stage_index", "run"]).itertuples(), start=1):
                if run.run_id not in by_run["episodes"]:
                    continue
                mine = by_run["episodes"][run.run_id]
                if pid == AUTONOMOUS:
                    folder, stem = building / "sourcedata" / "autonomous", ""
                elif (place := places[pid])[0] in layered:
                    subject, session = place
                    folder, stem = building / subject / f"ses-{session}" / "beh", f"{subject}_ses-{session}_"
                else:
                    folder, stem = building / place[0] / "beh", f"{place[0]}_"
                stem += f"task-{task}_acq-{labels.get(condition, bids_label(condition))}_run-{number}"
                periods = np.array([measured.get((run.run_id, int(e)), nominal) for e in mine["episode"]])
                write_run(folder, stem, protocol, condition, run.stage, mine, periods,
                          by_run["events"].get(run.run_id, events.iloc[:0]),
                          by_run["metrics"].get(run.run_id, metrics.iloc[:0]))
                written += 1
        for subject, held in layered.items():
            write_tsv(sessions_table(subject, held, sessions), building / subject / f"{subject}_sessions.tsv")
            write_json(SESSIONS_SIDECAR, building / subject / f"{subject}_sessions.json")
        write_tsv(table, building / "participants.tsv")
        write_json(participants_sidecar(people), building / "participants.json")
        write_json(dataset_description(meta, protocol, study_file), building / "dataset_description.json")
        (building / "README.md").write_text(readme(meta, protocol, study_file), encoding="utf-8")
        _move_into_place(building, out)
    except OSError as err:
        shutil.rmtree(building, ignore_errors=True)
        raise ExportError(f"could not write the tree: {err}; nothing was written to {out}") from None
    except BaseException:
        shutil.rmtree(building, ignore_errors=True)
        raise
    autonomous = int((recorded["participant"] == AUTONOMOUS).sum())
    return ExportSummary(out, persons, written - autonomous, autonomous, missing, len(runs) - len(recorded), layered)


def write_run(folder: Path, stem: str, protocol: Protocol, condition: str, stage: str, episodes: pd.DataFrame,
              periods: np.ndarray, events: pd.DataFrame, metrics: pd.DataFrame) -> None:
    """The four files of one run: ``<stem>_beh.tsv``, ``_events.tsv`` and their sidecars."""
    folder.mkdir(parents=True, exist_ok=True)
    beh = beh_table(episodes, condition, stage, metrics)
    write_tsv(beh, folder / f"{stem}_beh.tsv")
    instructions = next((c.instructions for c in protocol.conditions if c.id == condition), "")
    about = {"TaskName": protocol.task.name} | ({"Instructions": instructions} if instructions else {})
    measures = {metric_column(name): metric_sidecar(name, protocol.task.name) for name in set(metrics["name"])}
    write_json(about | describe(BEH_SIDECAR, beh, stage) | measures, folder / f"{stem}_beh.json")
    timeline = events_table(episodes, events, periods, condition, stage)
    write_tsv(timeline, folder / f"{stem}_events.tsv")
    write_json(events_sidecar(timeline, events, stage), folder / f"{stem}_events.json")


def _move_into_place(building: Path, out: Path) -> None:
    umask = os.umask(0)
    os.umask(umask)
    building.chmod(0o777 & ~umask)  # mkdtemp made it private
    try:
        if out.is_dir():
            out.rmdir()  # only an empty folder; one filled meanwhile is refused here
        building.rename(out)
    except OSError as err:
        raise ExportError(f"could not move the exported tree into {out}: {err.strerror or err}; "
                          "nothing was written there") from None


def dataset_description(meta: dict[str, str], protocol: Protocol, study_file: Path) -> dict:
    return {
        "Name": protocol.study.title or protocol.study.name,
        "BIDSVersion": BIDS_VERSION,
        "DatasetType": "raw",
        "GeneratedBy": [{
            "Name": "coach-study",
            "Version": meta.get("coach_study_version", "unknown"),
            "Description": (f"Recorded the study file {study_file.name} from the protocol "
                            f"{meta.get('protocol_path', '?')} (sha256 {meta.get('protocol_sha256', '?')}) at scale "
                            f"{meta.get('scale', 'full')}, study seed {meta.get('study_seed', '?')}, git commit "
                            f"{meta.get('git_commit', '?')}; exported to BIDS by coach-study {package_version()}."),
        }],
    }


def readme(meta: dict[str, str], protocol: Protocol, study_file: Path) -> str:
    """The README.md of the tree: what the study is and how the export chose its layout."""
    choices = __doc__.split("Choices\n-------\n", 1)[1].replace("``", "`")
    return (f"# {protocol.study.title}\n\n{protocol.study.description.strip()}\n\n"
            f"Exported from the study file `{study_file.name}` (protocol `{meta.get('protocol_path', '?')}`, "
            f"sha256 `{meta.get('protocol_sha256', '?')}`, scale {meta.get('scale', 'full')}) by coach-study "
            f"{package_version()}. Task: {protocol.task.name}; conditions: "
            f"{', '.join(c.id for c in protocol.conditions)}.\n\n## How the tree is laid out\n\n{choices}")
