"""The BIDS export: on a small simulated study, plus a person's live run and an autonomous run; and on a
live study file of two people, one of whom took two sessions."""

import json
import shutil
import subprocess
from datetime import datetime, timedelta, timezone
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from study.cli import main
from study.export import ExportError, acq_time, export_bids, subject_sessions
from study.interfaces import EpisodeRecord, EpisodeTiming, InputEvent
from study.live.scripted import ScriptedParticipant, tap
from study.live.session import SessionOptions, run_session
from study.protocol.files import ProtocolFile, parse
from study.protocol.plan import AUTONOMOUS
from study.roster import Roster
from study.running import simulate
from study.store import Store

QUICK = (Path(__file__).parents[1] / "protocols" / "example-quick.toml").read_text()
PERIOD = 0.02  # s: Cart-Pole's tau (Gymnasium's too) at speed 1, the period of every simulated run
# One practice run before the two teaching runs, so run-1 is practice and run-2, run-3 teaching.
TEXT = (QUICK.replace("episodes = 20", "episodes = 2").replace("simulated = 4", "simulated = 2")
        .replace("max_steps = 1000", "max_steps = 40")
        .replace('[[stages]]\nkind = "teaching"', '[[stages]]\nkind = "practice"\nepisodes = 1\n\n[[stages]]\nkind = "teaching"'))
# A person's live run: two episodes with measured control periods, and their raw input events.
LIVE = [(10, 0.05, [InputEvent(0, 1.25, "keyboard", "left", "down"), InputEvent(5, 1.50, "keyboard", "left", "up")]),
        (8, 0.04, [InputEvent(3, 2.75, "gesture", "thumbs_up", "gesture")])]
LIVE_ONSETS = {("episode", 0): 0.0, ("keypress", 0): 0.0, ("keyrelease", 0): 0.25,
               ("episode", 1): 0.5, ("gesture", 1): 0.5 + 3 * 0.04}


def record(run_id, episode, length, **extra):
    return EpisodeRecord(run_id, episode, float(length), length, 1, True, None, 0, {"x": np.zeros(1)}, {"g": 1}, **extra)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """The study file, with sub-01's live coach run and an autonomous run added, and a roster."""
    folder = tmp_path_factory.mktemp("study")
    path = simulate(ProtocolFile(TEXT, "test.toml"), folder, progress=False)
    store = Store.open(path, write=True)
    store.db.execute("INSERT INTO runs VALUES (1001, 'sub-01', 'coach', 0, 'teaching', 2, 0, 2, '[90, 0, 2, 0]')")
    store.db.execute(f"INSERT INTO runs VALUES (1002, '{AUTONOMOUS}', 'coach-no-h', 0, 'teaching', 2, 0, 2, '[0, 1, 2, 0]')")
    store.db.execute("INSERT INTO runs VALUES (1003, 'sub-01', 'coach-no-h', 1, 'teaching', 2, 0, 2, '[90, 1, 2, 0]')")
    store.commit([record(1001, e, length, events=events, timing=EpisodeTiming(period, 0, 0.0, 0.0))
                  for e, (length, period, events) in enumerate(LIVE)])
    store.commit([record(1002, 0, 30, metrics={"scored": 1.0, "dribbling_time": 3.5}), record(1002, 1, 35)])
    # run 1003 has no episode yet
    store.close()
    roster = Roster.load(folder / "participants")
    roster.add("sub-01", 27, "student", "A")
    roster.add("sub-02", 31, "engineer", "B")  # in the roster, not in this study
    return path, roster.folder


@pytest.fixture(scope="module")
def tree(study, tmp_path_factory):
    out = tmp_path_factory.mktemp("export") / "bids"
    summary = export_bids(study[0], out, study[1])
    return out, summary


@pytest.fixture(scope="module")
def store_tables(study):
    store = Store.open(study[0])
    try:
        runs = pd.read_sql_query("SELECT * FROM runs", store.db)
        episodes = pd.read_sql_query("SELECT * FROM episodes ORDER BY run_id, episode", store.db)
        return runs, episodes, store.meta()
    finally:
        store.close()


def expected_files(runs, episodes):
    """{run_id: (folder, stem)} of every run with an episode: runs numbered per participant and
    condition across the stages in order, as the README of the tree says."""
    files = {}
    for (pid, condition), group in runs.groupby(["participant", "condition"]):
        for number, run in enumerate(group.sort_values(["stage_index", "run"]).itertuples(), start=1):
            if run.run_id in set(episodes["run_id"]):
                acq = condition.replace("-", "")
                if pid == AUTONOMOUS:
                    files[run.run_id] = ("sourcedata/autonomous", f"task-cartpole_acq-{acq}_run-{number}")
                else:
                    files[run.run_id] = (f"{pid}/beh", f"{pid}_task-cartpole_acq-{acq}_run-{number}")
    return files


def read_tsv(path):
    return pd.read_csv(path, sep="\t", na_values="n/a", keep_default_na=False)


def test_every_file_bids_asks_for_is_there(tree, store_tables):
    out, summary = tree
    runs, episodes, meta = store_tables
    description = json.loads((out / "dataset_description.json").read_text())
    assert description["Name"] == parse(TEXT).study.title
    assert description["BIDSVersion"] == "1.9.0" and description["DatasetType"] == "raw"
    generated = description["GeneratedBy"][0]
    assert generated["Name"] == "coach-study" and generated["Version"] == meta["coach_study_version"]
    assert meta["protocol_sha256"] in generated["Description"]
    for name in ("participants.tsv", "participants.json", "README.md"):
        assert (out / name).is_file()
    files = expected_files(runs, episodes)
    assert len(files) == 2 * 3 * 3 + 2  # simulated: 2 participants x 3 conditions x 3 runs; sub-01's and the autonomous run
    for folder, stem in files.values():
        for suffix in ("_events.tsv", "_events.json", "_beh.tsv", "_beh.json"):
            assert (out / folder / f"{stem}{suffix}").is_file(), f"{folder}/{stem}{suffix}"
    written = {p.relative_to(out).as_posix() for p in out.rglob("*.tsv")} - {"participants.tsv"}
    assert len(written) == 2 * len(files)  # nothing else, and nothing for the run without an episode
    assert summary.runs == len(files) - 1 and summary.autonomous_runs == 1 and summary.unrecorded_runs == 1
    assert not list(out.parent.glob(".bids.partial-*"))


def test_participants_tsv_lists_exactly_the_study_participants(tree):
    out, summary = tree
    table = read_tsv(out / "participants.tsv")
    assert list(table.columns) == ["participant_id", "age", "occupation", "group", "simulated"]
    assert table["participant_id"].tolist() == ["sub-01", "sub-sim01", "sub-sim02"]  # no autonomous, no sub-02
    person = table.iloc[0]
    assert (person["age"], person["occupation"], person["group"], person["simulated"]) == (27, "student", "A", False)
    assert table.iloc[1:][["age", "occupation", "group"]].isna().all().all() and table.iloc[1:]["simulated"].all()
    assert sorted(p.name for p in out.glob("sub-*")) == ["sub-01", "sub-sim01", "sub-sim02"]
    assert summary.not_in_roster == []


def exported(request, which):
    """The tree of the simulated study file (``tree``) or of the live one (``live``)."""
    return request.getfixturevalue("tree")[0] if which == "tree" else request.getfixturevalue("live")[2]


@pytest.mark.parametrize("which", ["tree", "live"])
def test_every_events_tsv_has_onset_duration_trial_type_sorted_and_not_negative(request, which):
    out = exported(request, which)
    paths = sorted(out.rglob("*_events.tsv"))
    assert paths
    for path in paths:
        table = read_tsv(path)
        assert list(table.columns[:3]) == ["onset", "duration", "trial_type"], path
        for column in ("onset", "duration"):
            assert pd.api.types.is_numeric_dtype(table[column]) and (table[column] >= 0).all(), path
        assert table["onset"].is_monotonic_increasing, path


def test_simulated_episodes_follow_one_another_on_the_control_clock(tree, store_tables):
    out, _ = tree
    runs, episodes, _ = store_tables
    folder, stem = expected_files(runs, episodes)[1]
    table = read_tsv(out / folder / f"{stem}_events.tsv")
    lengths = episodes[episodes["run_id"] == 1]["length"].to_numpy()
    assert (table["trial_type"] == "episode").all()
    np.testing.assert_allclose(table["duration"], lengths * PERIOD)
    np.testing.assert_allclose(table["onset"], np.concatenate([[0], np.cumsum(lengths)[:-1]]) * PERIOD)


def test_beh_tsv_rows_equal_the_store_episodes_of_their_run(tree, store_tables):
    out, _ = tree
    runs, episodes, _ = store_tables
    for run_id, (folder, stem) in expected_files(runs, episodes).items():
        table = read_tsv(out / folder / f"{stem}_beh.tsv")
        mine = episodes[episodes["run_id"] == run_id]
        assert table[["episode", "return", "length", "feedback_steps", "terminated"]].values.tolist() == \
            mine[["episode", "episode_return", "length", "corrections", "terminated"]].values.tolist()
        run = runs[runs["run_id"] == run_id].iloc[0]
        assert set(table["stage"]) == {run["stage"]} and set(table["condition"]) == {run["condition"]}
        if run["participant"].startswith("sub-sim"):  # the planned runs: practice first
            assert (run["stage"] == "practice") == stem.endswith("run-1")


def test_task_measures_are_columns_of_beh_tsv(tree):
    out, _ = tree
    table = read_tsv(out / "sourcedata" / "autonomous" / "task-cartpole_acq-coachnoh_run-1_beh.tsv")
    assert list(table.columns[-2:]) == ["dribbling_time", "scored"]
    assert table["scored"].tolist()[0] == 1.0 and table["dribbling_time"].tolist()[0] == 3.5
    assert table[["scored", "dribbling_time"]].iloc[1].isna().all()  # an episode without measures


@pytest.mark.parametrize("which", ["tree", "live"])
def test_sidecars_describe_every_column(request, which):
    out = exported(request, which)
    for path in [*out.rglob("*_events.tsv"), *out.rglob("*_beh.tsv"), *out.rglob("*_sessions.tsv"),
                 out / "participants.tsv"]:
        table = read_tsv(path)
        sidecar = json.loads(path.with_suffix(".json").read_text())
        for column in table.columns:
            assert sidecar[column]["LongName"] and sidecar[column]["Description"], f"{path}: {column}"
        if "trial_type" in table:
            assert set(table["trial_type"]) == set(sidecar["trial_type"]["Levels"]), path
        if "stage" in table:
            assert set(table["stage"]) <= set(sidecar["stage"]["Levels"]), path
    assert json.loads((out / "participants.json").read_text())["age"]["Units"] == "year"


def test_input_events_appear_at_their_control_steps(tree):
    out, _ = tree
    table = read_tsv(out / "sub-01" / "beh" / "sub-01_task-cartpole_acq-coach_run-1_events.tsv")
    onsets = {(t, e): o for t, e, o in table[["trial_type", "episode", "onset"]].itertuples(index=False)}
    assert onsets == pytest.approx(LIVE_ONSETS)
    assert table["trial_type"].tolist() == ["episode", "keypress", "keyrelease", "episode", "gesture"]
    np.testing.assert_allclose(table[table["trial_type"] == "episode"]["duration"], [10 * 0.05, 8 * 0.04])
    events = table[table["trial_type"] != "episode"]
    assert events["value"].tolist() == ["left", "left", "thumbs_up"]
    assert events["device"].tolist() == ["keyboard", "keyboard", "gesture"]
    assert events["step"].tolist() == [0, 5, 3] and events["duration"].eq(0).all()
    assert events["recorded_time"].tolist() == [1.25, 1.50, 2.75]


def test_a_non_empty_out_is_refused_and_left_alone(study, tmp_path, capsys):
    out = tmp_path / "bids"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    with pytest.raises(ExportError, match="is not empty; the export writes only into a new or empty folder"):
        export_bids(study[0], out, None)
    assert main(["export", str(study[0]), "--bids", str(out)]) == 1
    assert capsys.readouterr().err.startswith(f"error: {out} is not empty")
    assert [p.name for p in out.iterdir()] == ["notes.txt"] and (out / "notes.txt").read_text() == "mine"
    assert [p.name for p in tmp_path.iterdir()] == ["bids"]  # no half-built tree beside it


def test_the_command_writes_into_an_empty_folder_and_notes_who_is_not_in_the_roster(study, tmp_path, capsys):
    other = tmp_path / "roster"
    Roster.load(other).add("sub-05", 50, "teacher", "B")
    out = tmp_path / "bids"
    out.mkdir()
    assert main(["export", str(study[0]), "--bids", str(out), "--roster", str(other)]) == 0
    printed = capsys.readouterr().out
    assert f"wrote {out}: 3 participants, 19 runs, 1 autonomous runs" in printed
    assert "note: sub-01 not in the roster" in printed and "1 planned runs have no recorded episode" in printed
    assert read_tsv(out / "participants.tsv").set_index("participant_id").loc["sub-01", ["age", "group"]].isna().all()


def test_a_failed_write_leaves_no_tree_behind(study, tmp_path, monkeypatch):
    def full_disk(*args):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("study.export.write_run", full_disk)
    with pytest.raises(ExportError, match="No space left on device.*; nothing was written to"):
        export_bids(study[0], tmp_path / "bids", None)
    assert list(tmp_path.iterdir()) == []


def test_a_roster_folder_without_a_roster_is_refused(study, tmp_path):
    with pytest.raises(ExportError, match="no participants.tsv there"):
        export_bids(study[0], tmp_path / "bids", tmp_path / "typo")
    assert not (tmp_path / "bids").exists()


@pytest.mark.skipif(shutil.which("bids-validator-deno") is None,
                    reason="the BIDS validator is not installed (pip install bids-validator-deno)")
def test_the_bids_validator_finds_no_error(tree):
    """The reference validator of the BIDS project; warnings (no Authors, no License) are allowed."""
    result = subprocess.run(["bids-validator-deno", str(tree[0]), "--format", "json"], capture_output=True,
                            text=True, timeout=120)
    issues = json.loads(result.stdout)["issues"]["issues"]
    assert [i for i in issues if i["severity"] == "error"] == []


# A live study file: sub-01 takes the protocol once, sub-02 twice (a new session after a finished one).
LIVE_TEXT = (QUICK.replace("max_steps = 1000", "max_steps = 40")
             .replace('kind = "teaching"\nruns = 2\nepisodes = 20', 'kind = "teaching"\nruns = 1\nepisodes = 2'))
ROSTER = "participant_id\tage\toccupation\tgroup\nsub-01\t24\tstudent\tA\nsub-02\t35\tnurse\tB\n"


def live_script(place):
    """RIGHT at steps 3, 10, 17, ... and LEFT at steps 5, 16, 27, ... of every episode."""
    return (tap("right") if place.step % 7 == 3 else []) + (tap("left") if place.step % 11 == 5 else [])


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    """The live study file, each session's wall-clock span (UTC, whole seconds), and its export."""
    folder = tmp_path_factory.mktemp("live")
    (folder / "roster").mkdir()
    (folder / "roster" / "participants.tsv").write_text(ROSTER)
    (folder / "p.toml").write_text(LIVE_TEXT)
    spans = {}
    for participant, new_session in (("sub-02", False), ("sub-01", False), ("sub-02", True)):
        before = datetime.now(timezone.utc).replace(microsecond=0)
        result = run_session(folder / "p.toml", participant, folder / "studies", folder / "roster",
                             SessionOptions(driver=ScriptedParticipant(live_script), pace=False,
                                            new_session=new_session, log=lambda message: None))
        spans[result.label] = (before, datetime.now(timezone.utc))
        assert result.status == "finished"
    out = folder / "bids"
    summary = export_bids(result.path, out, folder / "roster")
    return result.path, spans, out, summary


def test_a_person_of_two_sessions_has_every_run_in_a_session_folder(live):
    path, _, out, summary = live
    assert summary.sessions == {"sub-02": [1, 2]} and summary.participants == ["sub-01", "sub-02"]
    assert sorted(p.relative_to(out).as_posix() for p in (out / "sub-02").iterdir()) == [
        "sub-02/ses-1", "sub-02/ses-2", "sub-02/sub-02_sessions.json", "sub-02/sub-02_sessions.tsv"]
    assert [p.name for p in (out / "sub-01").iterdir()] == ["beh"]  # one session: no session level
    store = Store.open(path)
    episodes = store.episodes()
    store.close()
    for label, folder, prefix in (("sub-02", "sub-02/ses-1/beh", "sub-02_ses-1"),
                                  ("sub-02_ses-2", "sub-02/ses-2/beh", "sub-02_ses-2"),
                                  ("sub-01", "sub-01/beh", "sub-01")):
        mine = episodes[episodes.participant == label]
        assert len(mine) == 3 * 2  # 3 conditions x 1 teaching run of 2 episodes
        files = sorted(p.name for p in (out / folder).iterdir())
        assert files == sorted(f"{prefix}_task-cartpole_acq-{c.replace('-', '')}_run-1{suffix}"
                               for c in set(mine.condition)
                               for suffix in ("_beh.tsv", "_beh.json", "_events.tsv", "_events.json"))
        for condition, rows in mine.groupby("condition"):
            table = read_tsv(out / folder / f"{prefix}_task-cartpole_acq-{condition.replace('-', '')}_run-1_beh.tsv")
            assert table[["return", "length", "feedback_steps"]].values.tolist() == \
                rows[["episode_return", "length", "corrections"]].values.tolist()


def test_participants_tsv_lists_a_person_of_two_sessions_once(live):
    table = read_tsv(live[2] / "participants.tsv")
    assert table[["participant_id", "age", "occupation", "group"]].values.tolist() == [
        ["sub-01", 24, "student", "A"], ["sub-02", 35, "nurse", "B"]]


def test_sessions_tsv_gives_each_session_start_that_lines_up_its_input_events(live):
    _, spans, out, _ = live
    table = read_tsv(out / "sub-02" / "sub-02_sessions.tsv")
    assert list(table.columns) == ["session_id", "acq_time", "status"]
    assert table["session_id"].tolist() == ["ses-1", "ses-2"] and table["status"].tolist() == ["finished"] * 2
    sidecar = json.loads((out / "sub-02" / "sub-02_sessions.json").read_text())
    assert all(sidecar[c]["LongName"] and sidecar[c]["Description"] for c in table.columns)
    assert set(table["status"]) <= set(sidecar["status"]["Levels"])
    for session, label, start in zip((1, 2), ("sub-02", "sub-02_ses-2"), table["acq_time"]):
        assert start.endswith("Z")  # UTC, the only zone BIDS datetimes name
        start = datetime.fromisoformat(start[:-1]).replace(tzinfo=timezone.utc)
        before, after = spans[label]
        assert before <= start <= after  # the test's own clock around the session
        events = pd.concat([read_tsv(p) for p in (out / "sub-02" / f"ses-{session}" / "beh").glob("*_events.tsv")])
        recorded = events["recorded_time"].dropna()
        assert len(recorded) > 0
        moments = [start + timedelta(seconds=t) for t in recorded]
        # acq_time is cut to the second, and recorded_time counts from just after it: an event's
        # acq_time + recorded_time is at most its true time, and at least the session's start.
        assert before <= min(moments) and max(moments) <= after


def test_a_person_with_only_a_later_session_recorded_is_in_its_session_folder(live, tmp_path):
    """sub-02's first session without an episode (as if it had been aborted at once): their second
    session still goes to ses-2, the label the study file gives it, and sessions.tsv lists only it."""
    copy = tmp_path / "live.sqlite"
    shutil.copy(live[0], copy)
    store = Store.open(copy, write=True)
    store.db.execute("DELETE FROM episodes WHERE run_id IN (SELECT run_id FROM runs WHERE participant = 'sub-02')")
    store.close()
    summary = export_bids(copy, tmp_path / "bids")
    assert summary.sessions == {"sub-02": [2]} and summary.participants == ["sub-01", "sub-02"]
    assert sorted(p.name for p in (tmp_path / "bids" / "sub-02").iterdir()) == [
        "ses-2", "sub-02_sessions.json", "sub-02_sessions.tsv"]
    assert read_tsv(tmp_path / "bids" / "sub-02" / "sub-02_sessions.tsv")["session_id"].tolist() == ["ses-2"]
    assert "ses-<n>" in (tmp_path / "bids" / "README.md").read_text()  # the tree says how sessions are laid out


def test_a_session_start_becomes_a_bids_datetime_in_utc():
    assert acq_time("2025-03-04T15:30:05+01:00") == "2025-03-04T14:30:05Z"  # the store's isoformat, another zone
    assert acq_time("2025-03-04T23:59:59+00:00") == "2025-03-04T23:59:59Z"
    assert pd.isna(acq_time(None))


def test_a_session_label_without_a_sessions_row_is_read_as_its_session():
    rows = pd.DataFrame({"participant": ["sub-07"], "session": [3], "label": ["sub-07_x"]})
    assert subject_sessions(["sub-07_x", "sub-04", "sub-04_ses-2", "sub-sim01"], rows) == {
        "sub-07_x": ("sub-07", 3), "sub-04": ("sub-04", 1), "sub-04_ses-2": ("sub-04", 2), "sub-sim01": ("sub-sim01", 1)}


def test_the_command_names_the_people_in_session_folders(live, tmp_path, capsys):
    assert main(["export", str(live[0]), "--bids", str(tmp_path / "bids")]) == 0
    assert "sub-02: sessions 1, 2, in sub-02/ses-<n>/ with sub-02/sub-02_sessions.tsv" in capsys.readouterr().out


@pytest.mark.skipif(shutil.which("bids-validator-deno") is None,
                    reason="the BIDS validator is not installed (pip install bids-validator-deno)")
def test_the_bids_validator_finds_no_error_in_a_tree_with_sessions(live):
    result = subprocess.run(["bids-validator-deno", str(live[2]), "--format", "json"], capture_output=True,
                            text=True, timeout=120)
    issues = json.loads(result.stdout)["issues"]["issues"]
    assert [i for i in issues if i["severity"] == "error"] == []
