"""Study files at the edges: files that are not study files are never changed, half-made and
missing-table files, read-only folders, two writers, kills during creation, full disks."""

import os
import shutil
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from records import committed, evaluated, every_table

from study.cli import main
from study.protocol.files import ProtocolFile, load
from study.running import simulate
from study.store import Store, StoreError, set_aside

ROOT = Path(__file__).parents[1]
QUICK = (ROOT / "protocols" / "example-quick.toml").read_text()
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}


def small(episodes=3, max_steps=100, participants=1):
    return (QUICK.replace("episodes = 20", f"episodes = {episodes}").replace("max_steps = 1000", f"max_steps = {max_steps}")
            .replace("simulated = 4", f"simulated = {participants}"))


def tables(path):
    """The records that must be reproduced exactly: runs, episodes, traces, snapshots."""
    db = sqlite3.connect(path)
    out = [db.execute(f"SELECT * FROM {table} ORDER BY {key}").fetchall()
           for table, key in (("runs", "run_id"), ("episodes", "run_id, episode"), ("traces", "run_id, episode"),
                              ("snapshots", "run_id, episode"))]
    db.close()
    return out


def one_line(capsys):
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in captured.err + captured.out, captured.err
    return lines[0]


def other_applications_database(path, wal=False):
    db = sqlite3.connect(path)
    if wal:
        db.execute("PRAGMA journal_mode = WAL")
    db.execute("CREATE TABLE notes (id INTEGER PRIMARY KEY, text TEXT)")
    db.execute("INSERT INTO notes (text) VALUES ('mine')")
    db.commit()
    db.close()


NOT_STUDIES = {
    "empty": (lambda p: p.write_bytes(b""), "not a study file (not an SQLite database)"),
    "text": (lambda p: p.write_text("notes\n"), "not a study file (not an SQLite database)"),
    "another application's database": (other_applications_database, "not a study file (it has no episodes, events"),
    "another application's WAL database": (lambda p: other_applications_database(p, wal=True), "not a study file"),
}


@pytest.mark.parametrize("kind", NOT_STUDIES)
def test_a_file_that_is_not_a_study_file_is_refused_and_left_as_it_was(kind, tmp_path, capsys):
    make, fragment = NOT_STUDIES[kind]
    folder = tmp_path / "out"
    folder.mkdir()
    path = folder / "example-quick.sqlite"
    make(path)
    before = {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in folder.iterdir()}
    protocol = tmp_path / "p.toml"
    protocol.write_text(QUICK)
    for command in (["report", str(path)], ["simulate", str(protocol), "--out", str(folder), "--resume", "--no-progress"],
                    ["simulate", str(protocol), "--out", str(folder), "--overwrite", "--no-progress"],
                    ["export", str(path), "--bids", str(tmp_path / "bids")], ["replay", str(path)]):
        assert main(command) == 1, command
        line = one_line(capsys)
        assert str(path) in line and fragment in line, line
    assert {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in folder.iterdir()} == before  # not even a lock file


def test_a_study_file_missing_a_table_is_one_line(tmp_path, capsys):
    path = simulate(ProtocolFile(small(episodes=1)), tmp_path, progress=False)
    db = sqlite3.connect(path)
    db.execute("DROP TABLE snapshots")
    db.commit()
    db.close()
    assert main(["report", str(path)]) == 1
    assert one_line(capsys).endswith("not a study file (it has no snapshots table)")


def test_a_folder_given_as_a_study_file_says_so(tmp_path, capsys):
    assert main(["report", str(tmp_path)]) == 1
    assert one_line(capsys) == f"error: {tmp_path} is a folder, not a study file"


def test_resume_of_a_study_not_made_yet_starts_it(tmp_path):
    path = simulate(ProtocolFile(small()), tmp_path / "a", resume=True, progress=False)
    whole = simulate(ProtocolFile(small()), tmp_path / "b", progress=False)
    assert tables(path) == tables(whole)


def test_a_creation_killed_before_it_finished_leaves_no_study_and_is_cleaned_up(tmp_path):
    leftover = tmp_path / ".example-quick.sqlite.creating"
    leftover.write_bytes(b"SQLite format 3\x00 half")  # what a creation killed before its link leaves
    path = simulate(ProtocolFile(small()), tmp_path, progress=False)
    assert not leftover.exists() and Store.open(path).episodes_done()


def test_a_second_writer_is_told_who_writes_the_study(tmp_path, capsys):
    protocol = tmp_path / "p.toml"
    protocol.write_text(small(episodes=40, max_steps=1000, participants=3))
    out = tmp_path / "out"
    writer = subprocess.Popen([sys.executable, "-m", "study.cli", "simulate", str(protocol), "--out", str(out),
                               "--no-progress"], env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while not (out / "example-quick.sqlite").exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        for command in (["simulate", str(protocol), "--out", str(out), "--resume", "--no-progress"],
                        ["simulate", str(protocol), "--out", str(out), "--overwrite", "--no-progress"]):
            assert main(command) == 1
            line = one_line(capsys)
            assert f"another process is writing this study: process {writer.pid} on" in line, line
            assert f"(study simulate {protocol} --out {out} --no-progress)" in line, line
    finally:
        writer.kill()
        writer.wait()
    assert main(["simulate", str(protocol), "--out", str(out), "--resume", "--no-progress"]) == 0  # the kill freed it


def test_overwrite_sets_aside_a_study_file_and_nothing_else(tmp_path):
    path = simulate(ProtocolFile(small(episodes=1)), tmp_path, progress=False)
    moved = set_aside(path)
    assert moved.exists() and not path.exists()
    text = tmp_path / "notes.sqlite"
    text.write_text("mine")
    with pytest.raises(StoreError, match="not a study file"):
        set_aside(text)
    assert text.read_text() == "mine"


def test_sigkill_in_the_first_second_then_resume_gives_the_uninterrupted_records_twenty_times(tmp_path):
    text = small(episodes=2, max_steps=200)
    whole = tables(simulate(ProtocolFile(text), tmp_path / "whole", progress=False))
    protocol = tmp_path / "p.toml"
    protocol.write_text(text)
    delays = np.random.default_rng(20).uniform(0.0, 1.0, 20)
    for attempt, delay in enumerate(delays):
        out = tmp_path / f"killed-{attempt}"
        process = subprocess.Popen([sys.executable, "-m", "study.cli", "simulate", str(protocol), "--out", str(out),
                                    "--no-progress"], env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(delay)
        process.send_signal(signal.SIGKILL)
        process.wait()
        assert main(["simulate", str(protocol), "--out", str(out), "--resume", "--no-progress"]) == 0, attempt
        assert tables(out / "example-quick.sqlite") == whole, attempt


#: Studies that keep every third snapshot: Cart-Pole runs whose batches regroup as runs finish,
#: and dribbling runs evaluated from their teaching runs' final snapshots.
EVERY_THIRD = {
    "regrouped batches": (small(episodes=10, max_steps=300, participants=2)
                          .replace("trace_stride = 1", "trace_stride = 1\nsnapshot_every = 3"), "example-quick"),
    "evaluation runs": (evaluated(8, "snapshot_every = 3"), "evaluated"),
}


def to_simulate_again(path):
    """The runs with episodes recorded after their last kept snapshot."""
    db = sqlite3.connect(f"{path.as_uri()}?mode=ro", uri=True)
    try:
        return db.execute("SELECT COUNT(*) FROM (SELECT run_id, MAX(episode) AS last FROM episodes GROUP BY run_id)"
                          " LEFT JOIN (SELECT run_id, MAX(episode) AS kept FROM snapshots GROUP BY run_id)"
                          " USING (run_id) WHERE kept IS NULL OR kept < last").fetchone()[0]
    finally:
        db.close()


@pytest.mark.parametrize("kind", EVERY_THIRD)
def test_a_study_keeping_every_third_snapshot_killed_at_random_points_resumes_to_identical_tables(kind, tmp_path):
    text, name = EVERY_THIRD[kind]
    protocol = tmp_path / "p.toml"
    protocol.write_text(text)
    whole = every_table(simulate(load(protocol), tmp_path / "whole", progress=False))
    planned = len(whole["episodes"])
    command = ["simulate", str(protocol), "--out", str(tmp_path / "killed"), "--resume", "--no-progress"]
    study = tmp_path / "killed" / f"{name}.sqlite"
    rng = np.random.default_rng(14)
    landed, again = 0, 0
    for quarter in range(4):  # each kill at a random episode of another quarter of the study
        target = int(rng.integers(max(1, quarter * planned // 4), (quarter + 1) * planned // 4))
        process = subprocess.Popen([sys.executable, "-m", "study.cli", *command], env=ENV,
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 120
        while committed(study) < target and process.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
        process.send_signal(signal.SIGKILL)
        process.wait()
        landed += committed(study) < planned
        again += to_simulate_again(study)
    assert landed and again, "a kill must leave episodes recorded after a run's last kept snapshot"
    assert main(command) == 0
    assert every_table(study) == whole


# --- read-only folders and full disks, on a tmpfs of our own --------------------------------------


@pytest.fixture
def small_disk(tmp_path):
    """A folder on a tmpfs of 1 MB, which the test may remount read-only or larger; skipped where
    mounting is not allowed (the in-process tests below simulate a full disk instead)."""
    folder = tmp_path / "disk"
    folder.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(folder)], capture_output=True).returncode:
        pytest.skip("mounting a tmpfs is not allowed here")
    try:
        yield folder
    finally:
        subprocess.run(["umount", "-l", str(folder)], capture_output=True)


def remount(folder, options):
    subprocess.run(["mount", "-o", f"remount,{options}", str(folder)], check=True, capture_output=True)


def test_a_study_in_a_read_only_folder_gets_its_report(small_disk, tmp_path, capsys):
    remount(small_disk, "size=16m")
    path = simulate(ProtocolFile(small(episodes=1)), small_disk, progress=False)
    remount(small_disk, "ro")
    assert main(["report", str(path), "--out", str(tmp_path / "report")]) == 0
    assert (tmp_path / "report" / "report.html").exists()
    assert main(["simulate", str(ROOT / "protocols" / "example-quick.toml"), "--out", str(small_disk), "--resume"]) == 1
    assert "cannot write in" in one_line(capsys)


def test_a_full_disk_during_simulate_keeps_every_episode_and_resume_is_identical(small_disk, tmp_path, capsys):
    protocol = tmp_path / "p.toml"
    protocol.write_text(small(episodes=12, max_steps=300, participants=2))
    command = ["simulate", str(protocol), "--out", str(small_disk), "--no-progress"]
    assert main(command) == 1
    line = one_line(capsys)
    assert "disk is full" in line and "every episode recorded before is intact" in line and "--resume" in line, line
    kept = tables(small_disk / "example-quick.sqlite")
    assert 0 < len(kept[1]) < 2 * 3 * 2 * 12
    remount(small_disk, "size=64m")
    assert main(command + ["--resume"]) == 0
    whole = simulate(ProtocolFile(small(episodes=12, max_steps=300, participants=2)), tmp_path / "whole", progress=False)
    resumed = tables(small_disk / "example-quick.sqlite")
    assert resumed == tables(whole)
    assert set(kept[1]) <= set(resumed[1])


def contents(folder):
    """Every file under a folder, by relative path, with its bytes."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_a_full_disk_during_report_keeps_the_report_that_was_there(small_disk, tmp_path, capsys):
    path = simulate(ProtocolFile(small(episodes=2)), tmp_path, progress=False)
    report = small_disk / "report"
    assert main(["report", str(path), "--out", str(report)]) == 0
    before = contents(report)
    filler = small_disk / "filler"
    with open(filler, "wb") as file:
        try:
            while True:
                file.write(b"\0" * 65536)
        except OSError:
            pass
    assert main(["report", str(path), "--out", str(report)]) == 1
    line = one_line(capsys)
    assert "No space left on device" in line and "the page that was there is unchanged" in line
    assert contents(report) == before  # the page and its figures, and no temporary left


def test_a_full_disk_while_a_page_is_written_keeps_the_old_page_simulated(tmp_path, capsys, monkeypatch):
    path = simulate(ProtocolFile(small(episodes=2)), tmp_path, progress=False)
    assert main(["report", str(path), "--out", str(tmp_path / "report")]) == 0
    before = contents(tmp_path / "report")

    def no_space(handle):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("study.filesystem.os.fsync", no_space)
    assert main(["report", str(path), "--out", str(tmp_path / "report")]) == 1
    assert "No space left on device; the page that was there is unchanged" in one_line(capsys)
    assert contents(tmp_path / "report") == before


def test_a_full_disk_while_creating_a_study_leaves_nothing_simulated(tmp_path, monkeypatch):
    def no_space(source, target):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("study.store.os.link", no_space)
    with pytest.raises(StoreError, match="could not create the study file: No space left on device"):
        simulate(ProtocolFile(small()), tmp_path, progress=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["example-quick.sqlite.lock"]


def test_a_study_copied_whole_keeps_working(tmp_path):
    path = simulate(ProtocolFile(small(episodes=1)), tmp_path / "a", progress=False)
    copy = tmp_path / "b" / path.name
    copy.parent.mkdir()
    shutil.copy(path, copy)
    assert Store.open(copy).episodes_done() == Store.open(path).episodes_done()
