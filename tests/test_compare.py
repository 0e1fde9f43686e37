"""study compare: two runs of the same study are identical; a changed record is found and named."""

import shutil
import sqlite3
from pathlib import Path

import pytest
from test_runner_and_store import old_codec, small

from study.cli import main
from study.compare import compare
from study.protocol.files import ProtocolFile
from study.running import simulate


@pytest.fixture(scope="module")
def studies(tmp_path_factory):
    """The same small study twice, once keeping every snapshot and once every tenth (the default)."""
    out = tmp_path_factory.mktemp("studies")
    every = small(episodes=12, participants=1, **{"trace_stride = 1": "trace_stride = 1\nsnapshot_every = 1"})
    return [simulate(ProtocolFile(text, "p.toml"), out / name, progress=False)
            for text, name in ((every, "every"), (small(episodes=12, participants=1), "tenth"))]


def test_two_runs_of_a_study_are_identical_and_snapshots_compare_where_both_keep_them(studies, capsys):
    tables = {t.table: t for t in compare(*studies)}
    assert all(t.difference is None for t in tables.values())
    assert tables["episodes"].rows[0] == tables["episodes"].rows[1] == tables["episodes"].compared > 0
    snapshots = tables["snapshots"]
    assert snapshots.rows[0] == tables["episodes"].rows[0] and snapshots.compared == snapshots.rows[1] < snapshots.rows[0]
    assert main(["compare", str(studies[0]), str(studies[1])]) == 0
    assert "snapshots   identical" in capsys.readouterr().out


def copy(path: Path, to: Path) -> Path:
    to.mkdir()
    return Path(shutil.copy(path, to / path.name))


def test_a_changed_return_is_named_by_its_run_episode_and_column(studies, tmp_path, capsys):
    changed = copy(studies[1], tmp_path / "changed")
    with sqlite3.connect(changed) as db:
        run_id, episode = db.execute("SELECT run_id, episode FROM episodes ORDER BY run_id, episode LIMIT 1 OFFSET 5").fetchone()
        db.execute("UPDATE episodes SET episode_return = episode_return + 1e-12 WHERE run_id = ? AND episode = ?",
                   (run_id, episode))
    tables = {t.table: t for t in compare(studies[1], changed)}
    assert tables["episodes"].difference.startswith(f"run {run_id} (")
    assert tables["episodes"].difference.endswith(f"episode {episode}: episode_return")
    assert all(t.difference is None for name, t in tables.items() if name != "episodes")
    assert main(["compare", str(studies[1]), str(changed)]) == 1
    assert "episodes    DIFFERS: run" in capsys.readouterr().out


def test_a_missing_episode_and_a_changed_trace_are_found(studies, tmp_path):
    changed = copy(studies[1], tmp_path / "changed")
    with sqlite3.connect(changed) as db:
        db.execute("DELETE FROM episodes WHERE rowid = (SELECT MAX(rowid) FROM episodes)")
        db.execute("UPDATE traces SET data = (SELECT data FROM traces ORDER BY rowid LIMIT 1) "
                   "WHERE rowid = (SELECT MAX(rowid) FROM traces)")
    tables = {t.table: t for t in compare(studies[1], changed)}
    assert tables["episodes"].difference.startswith("only the first holds run")
    assert tables["traces"].difference.endswith(": data")


def test_blobs_are_compared_as_arrays_whatever_packed_them(studies, tmp_path):
    repacked = copy(studies[1], tmp_path / "npz")
    old_codec(repacked)
    with sqlite3.connect(studies[1]) as a, sqlite3.connect(repacked) as b:
        assert a.execute("SELECT data FROM traces LIMIT 1").fetchone() != b.execute("SELECT data FROM traces LIMIT 1").fetchone()
    assert all(t.difference is None for t in compare(studies[1], repacked))


def test_folders_compare_namesakes_and_bad_input_gets_one_line(studies, tmp_path, capsys):
    assert main(["compare", str(studies[0].parent), str(studies[1].parent)]) == 0
    assert "every study of" in capsys.readouterr().err
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["compare", str(studies[0].parent), str(empty)]) == 1
    assert "does not exist" in capsys.readouterr().out
    not_ours = tmp_path / "notes.sqlite"
    not_ours.write_text("my notes")
    assert main(["compare", str(studies[0]), str(not_ours)]) == 1
    assert "not a study file" in capsys.readouterr().out
    assert not_ours.read_text() == "my notes"
    assert main(["compare", str(studies[0]), str(empty)]) == 1
    assert capsys.readouterr().err.strip() == f"error: compare two study files or two folders: {studies[0]} and {empty} are one of each"
