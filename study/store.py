"""The study file: one SQLite database (WAL mode) per study, written one episode at a time.

Tables
------
meta       key/value provenance: schema version, protocol text and sha256, versions, seed
runs       one row per planned run: participant, condition, stage, run, spawn key
episodes   one row per finished episode: return, length, corrections, whether it terminated
traces     the episode's steps (arrays: obs, action, h, reward), every ``stride``-th step
snapshots  the learner's and teacher's state and the run's generator at the episode's end: of a
           simulated run every ``[record] snapshot_every``-th episode and its last, of a live
           one every episode
events     live sessions: every raw input event, its wall-clock time and the control step it
           was applied at
timing     live sessions: each episode's control period, late steps, largest lateness, jitter
metrics    a task's measures of an evaluation episode (the dribbling indices of 3.17), by name
sessions   live sessions: who, in which condition order, when, and whether finished, aborted or
           still running (the runs' participant label tells a person's second session, sub-03_ses-2)
parameters simulated participants' own models, drawn from a population or copied from a profile:
           one row per participant, condition, role and field (made only by a study that has them)

An episode, its trace and its snapshot (where it keeps one) are committed in one transaction,
synced to disk (``synchronous = FULL``) before the next batch step, so a crash loses at most the
episodes in progress. A resume continues each run from its last kept snapshot and simulates
again the episodes recorded after it, checking each against its record
(:meth:`Store.check_recorded`) and writing nothing for it.

The codec
---------
Traces and snapshots are blobs of named arrays (:func:`pack`): byte-shuffled (:func:`shuffle`),
then compressed by zstd at level 3. ``benchmarks/snapshot_codecs.py`` measured it on the
bicycle's snapshots against ``np.savez_compressed``, the codec before: on continuous SARSA's
77,175 float64 weights it packs in 1-1.5 ms instead of 44-83, unpacks in 0.5-0.8 ms instead of
3, and is 18% smaller, because a weight's sign and exponent bytes, alike across neighbours,
then stand together; zlib or zstd without the shuffle gain nothing on the near-random
mantissas, and only zstd's slowest level (19: 140 ms, 12% smaller) comes near. The tabular Q,
mostly its initial values, gets larger (5 to 9 kB at quick scale's last episode), which is
negligible beside. Old files stay readable: :func:`unpack` tells the codec by the blob's first
bytes, a zstd frame or the npz's zip archive.
"""

from __future__ import annotations

import io
import json
import math
import os
import sqlite3
from contextlib import contextmanager
from dataclasses import astuple
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pandas as pd
import zstandard

from study.errors import StudyError
from study.filesystem import Lock, LockHeld, sync_folder
from study.interfaces import EpisodeRecord, InputEvent

SCHEMA_VERSION = 2

SCHEMA = """
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE runs (
    run_id INTEGER PRIMARY KEY,
    participant TEXT NOT NULL,
    condition TEXT NOT NULL,
    position INTEGER NOT NULL,
    stage TEXT NOT NULL,
    stage_index INTEGER NOT NULL,
    run INTEGER NOT NULL,
    episodes_planned INTEGER NOT NULL,
    spawn_key TEXT NOT NULL,
    UNIQUE (participant, condition, stage_index, run)
);
CREATE TABLE episodes (
    run_id INTEGER NOT NULL REFERENCES runs,
    episode INTEGER NOT NULL,
    episode_return REAL NOT NULL,
    length INTEGER NOT NULL,
    corrections INTEGER NOT NULL,
    terminated INTEGER NOT NULL,
    PRIMARY KEY (run_id, episode)
);
CREATE TABLE traces (
    run_id INTEGER NOT NULL, episode INTEGER NOT NULL, stride INTEGER NOT NULL, data BLOB NOT NULL,
    PRIMARY KEY (run_id, episode)
);
CREATE TABLE snapshots (
    run_id INTEGER NOT NULL, episode INTEGER NOT NULL, state BLOB NOT NULL, generator TEXT NOT NULL,
    PRIMARY KEY (run_id, episode)
);
CREATE TABLE events (
    run_id INTEGER NOT NULL, episode INTEGER NOT NULL, step INTEGER NOT NULL, time REAL NOT NULL,
    device TEXT NOT NULL, name TEXT NOT NULL, kind TEXT NOT NULL
);
CREATE INDEX events_by_episode ON events (run_id, episode);
CREATE TABLE metrics (
    run_id INTEGER NOT NULL, episode INTEGER NOT NULL, name TEXT NOT NULL, value REAL NOT NULL,
    PRIMARY KEY (run_id, episode, name)
);
CREATE TABLE timing (
    run_id INTEGER NOT NULL, episode INTEGER NOT NULL, period REAL NOT NULL, late_steps INTEGER NOT NULL,
    max_late REAL NOT NULL, jitter_p99 REAL NOT NULL,
    PRIMARY KEY (run_id, episode)
);
CREATE TABLE sessions (
    session_id INTEGER PRIMARY KEY,
    participant TEXT NOT NULL,
    participant_index INTEGER NOT NULL,
    session INTEGER NOT NULL,
    label TEXT NOT NULL UNIQUE,
    condition_order TEXT NOT NULL,
    paced INTEGER NOT NULL,
    started TEXT NOT NULL,
    ended TEXT,
    status TEXT NOT NULL CHECK (status IN ('running', 'finished', 'aborted')),
    resumed INTEGER NOT NULL DEFAULT 0,
    UNIQUE (participant, session)
);
"""


#: A log beside the records: how long each ``study simulate`` ran and how many episodes it
#: recorded. Made by the first simulation that logs, so study files made before it are still
#: study files (it is not among :data:`TABLES`).
SIMULATIONS = """CREATE TABLE IF NOT EXISTS simulations (
    started TEXT NOT NULL, seconds REAL NOT NULL, episodes INTEGER NOT NULL, git_commit TEXT NOT NULL)"""


#: The models of simulated participants drawn from a population (:mod:`study.running.people`),
#: one row per field; a number's value, and every field's text as a protocol writes it. Made by
#: the first simulation that has them, so study files without them are still study files.
PARAMETERS = """CREATE TABLE IF NOT EXISTS parameters (
    participant TEXT NOT NULL, condition TEXT NOT NULL, role TEXT NOT NULL, name TEXT NOT NULL, value REAL,
    text TEXT NOT NULL, PRIMARY KEY (participant, condition, role, name))"""


class StoreError(StudyError, RuntimeError):
    """A study file that cannot be created, opened or written."""


#: How a blob of arrays begins: a zstd frame (:func:`pack`), or a zip archive, the npz that
#: ``np.savez_compressed`` wrote into study files before (``PK\x03\x04``, or ``PK\x05\x06`` for no arrays).
ZSTD_MAGIC = zstandard.FRAME_HEADER
NPZ_MAGIC = b"PK"

#: zstd's level for snapshots and traces (``benchmarks/snapshot_codecs.py``).
ZSTD_LEVEL = 3


def pack(arrays: dict[str, np.ndarray]) -> bytes:
    """The arrays as one blob: byte-shuffled (:func:`shuffle`), then compressed by zstd."""
    return zstandard.ZstdCompressor(level=ZSTD_LEVEL).compress(shuffle(arrays))


def unpack(blob: bytes) -> dict[str, np.ndarray]:
    """The arrays of a blob that :func:`pack` wrote, or of an npz from an older study file."""
    head = bytes(blob[: len(ZSTD_MAGIC)])
    if head == ZSTD_MAGIC:
        return unshuffle(zstandard.ZstdDecompressor().decompress(blob))
    if head.startswith(NPZ_MAGIC):
        with np.load(io.BytesIO(blob)) as data:
            return {k: data[k] for k in data.files}
    raise StoreError(f"a blob of arrays in an unknown format (it begins {head!r})")


def shuffle(arrays: dict[str, np.ndarray]) -> bytes:
    """The arrays' names, dtypes and shapes (a JSON header after its length, 4 bytes), then each
    array's bytes grouped by their place in an element: every element's first byte, then every
    second byte, and so on (the shuffle filter of HDF5 and Blosc). Neighbouring weights share
    their sign and exponent bytes, which then stand together and compress well, where the
    mantissas' low bytes, near random, do not."""
    arrays = {name: np.asarray(a) for name, a in arrays.items()}
    header = json.dumps([[name, a.dtype.str, a.shape] for name, a in arrays.items()]).encode()
    planes = [np.ascontiguousarray(a).reshape(-1).view(np.uint8).reshape(a.size, a.dtype.itemsize).T.tobytes()
              for a in arrays.values()]
    return b"".join([len(header).to_bytes(4, "little"), header, *planes])


def unshuffle(payload: bytes) -> dict[str, np.ndarray]:
    """The arrays that :func:`shuffle` laid out, each a writable array of its own."""
    length = int.from_bytes(payload[:4], "little")
    offset, out = 4 + length, {}
    for name, dtype, shape in json.loads(payload[4:offset]):
        dtype = np.dtype(dtype)
        count = math.prod(shape)
        planes = np.frombuffer(payload, np.uint8, count * dtype.itemsize, offset).reshape(dtype.itemsize, count)
        out[name] = planes.T.copy().view(dtype).reshape(shape)
        offset += count * dtype.itemsize
    return out


class Store:
    """A study file. Create it with :meth:`create`, open an existing one with :meth:`open`."""

    def __init__(self, path: Path, connection: sqlite3.Connection, lock: Lock | None = None):
        self.path = path
        self.db = connection
        self.lock = lock

    @classmethod
    def create(cls, path: str | Path, meta: dict[str, str]) -> Store:
        """A new study file, for writing; refuses to touch one that exists.

        The file appears whole: the schema and ``meta`` are written to a temporary file beside it,
        which is then linked into place, so a process killed while creating leaves no half-made
        study file (only the temporary one, which the next creation removes).
        """
        path = Path(path)
        if path.exists():
            check_study_file(path)  # says what it is when it is no study file
            raise StoreError(f"{path} already exists; resume it with --resume, or choose another --out")
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise StoreError(f"{path}: cannot create its folder: {err.strerror or err}") from None
        lock = _writer_lock(path)
        try:
            _build(path, meta)
            return cls(path, _connect(path), lock)
        except BaseException:
            lock.release()
            raise

    @classmethod
    def open(cls, path: str | Path, write: bool = False) -> Store:
        """An existing study file: checked without changing it, then opened for reading, or (with
        ``write``) for writing by this process alone."""
        path = Path(path)
        check_study_file(path)
        if not write:
            return cls(path, _connect_to_read(path))
        lock = _writer_lock(path)
        try:
            return cls(path, _connect(path), lock)
        except BaseException:
            lock.release()
            raise

    def close(self) -> None:
        self.db.close()
        if self.lock is not None:
            self.lock.release()

    def meta(self) -> dict[str, str]:
        return dict(self.db.execute("SELECT key, value FROM meta"))

    def add_runs(self, jobs: list) -> dict[tuple, int]:
        """Register the planned runs (already registered ones are kept); run ids by spawn key."""
        rows = [(j.participant, j.condition, j.position, j.stage, j.stage_index, j.run, j.episodes,
                 json.dumps(j.spawn_key)) for j in jobs]
        with self._writing("register the runs"):
            self.db.executemany(
                "INSERT OR IGNORE INTO runs (participant, condition, position, stage, stage_index, run,"
                " episodes_planned, spawn_key) VALUES (?, ?, ?, ?, ?, ?, ?, ?)", rows)
        return {tuple(json.loads(k)): i for i, k in self.db.execute("SELECT run_id, spawn_key FROM runs")}

    def episodes_done(self) -> dict[int, int]:
        """How many episodes each run has committed."""
        return dict(self.db.execute("SELECT run_id, COUNT(*) FROM episodes GROUP BY run_id"))

    def episodes_planned(self) -> int:
        return self.db.execute("SELECT COALESCE(SUM(episodes_planned), 0) FROM runs").fetchone()[0]

    def latest_snapshot(self, run_id: int) -> tuple[int, dict[str, np.ndarray], dict] | None:
        """The run's last kept snapshot: its episode, state and generator; None if it has none."""
        row = self.db.execute("SELECT episode, state, generator FROM snapshots WHERE run_id = ?"
                              " ORDER BY episode DESC LIMIT 1", (run_id,)).fetchone()
        return None if row is None else (row[0], unpack(row[1]), json.loads(row[2]))

    def last_snapshot(self, run_id: int) -> tuple[dict[str, np.ndarray], dict]:
        """The state and generator of the run's last kept snapshot: of its last episode once the
        run is finished (a run always keeps that one), of an earlier one while it is not."""
        latest = self.latest_snapshot(run_id)
        if latest is None:
            raise StoreError(f"{self.path}: run {run_id} has no snapshot recorded")
        return latest[1], latest[2]

    def commit(self, records: list[EpisodeRecord]) -> None:
        """Write finished episodes, with their traces and the snapshots they keep, in one transaction."""
        with self._writing("record the episode"):
            for r in records:
                self.db.execute("INSERT INTO episodes VALUES (?, ?, ?, ?, ?, ?)",
                                (r.run_id, r.episode, r.episode_return, r.length, r.corrections, int(r.terminated)))
                if r.trace is not None:
                    self.db.execute("INSERT INTO traces VALUES (?, ?, ?, ?)",
                                    (r.run_id, r.episode, r.trace_stride, pack(r.trace)))
                if r.keep_snapshot:
                    self.db.execute("INSERT INTO snapshots VALUES (?, ?, ?, ?)",
                                    (r.run_id, r.episode, pack(r.state), json.dumps(r.generator)))
                self.db.executemany("INSERT INTO events VALUES (?, ?, ?, ?, ?, ?, ?)",
                                    [(r.run_id, r.episode, *astuple(e)) for e in r.events])
                self.db.executemany("INSERT INTO metrics VALUES (?, ?, ?, ?)",
                                    [(r.run_id, r.episode, k, v) for k, v in r.metrics.items()])
                if r.timing is not None:
                    self.db.execute("INSERT INTO timing VALUES (?, ?, ?, ?, ?, ?)",
                                    (r.run_id, r.episode, *astuple(r.timing)))

    def check_recorded(self, records: list[EpisodeRecord]) -> None:
        """Compare episodes simulated again with their records, and write nothing: a StoreError
        names the first that differs (its return, length, corrections, end, trace or measures)."""
        for r in records:
            row = self.db.execute("SELECT episode_return, length, corrections, terminated FROM episodes"
                                  " WHERE run_id = ? AND episode = ?", (r.run_id, r.episode)).fetchone()
            trace = self.db.execute("SELECT stride, data FROM traces WHERE run_id = ? AND episode = ?",
                                    (r.run_id, r.episode)).fetchone()
            metrics = dict(self.db.execute("SELECT name, value FROM metrics WHERE run_id = ? AND episode = ?",
                                           (r.run_id, r.episode)))
            differs = ("it is not recorded" if row is None
                       else "its return, length, corrections or end" if tuple(row) != (
                           r.episode_return, r.length, r.corrections, int(r.terminated))
                       else "its trace" if not _same_trace(r, trace)
                       else "its measures" if metrics != r.metrics else None)
            if differs:
                raise StoreError(
                    f"{self.path}: run {r.run_id}, episode {r.episode + 1}, simulated again from the run's last "
                    f"snapshot, differs from its record ({differs}); the study was recorded by other code or on "
                    "another machine (its meta table says which): resume it there, or start a new study with "
                    "another --out")

    def log_simulation(self, started: str, seconds: float, episodes: int, git_commit: str) -> None:
        """Add one simulation's wall time, its episodes recorded and its code to the log."""
        with self._writing("log the simulation's time"):
            self.db.execute(SIMULATIONS)
            self.db.execute("INSERT INTO simulations VALUES (?, ?, ?, ?)", (started, seconds, episodes, git_commit))

    def add_parameters(self, rows: list[tuple]) -> None:
        """Record simulated participants' models (participant, condition, role, name, value, text);
        rows already there are kept."""
        if not rows:
            return
        with self._writing("record the participants' parameters"):
            self.db.execute(PARAMETERS)
            self.db.executemany("INSERT OR IGNORE INTO parameters VALUES (?, ?, ?, ?, ?, ?)", rows)

    def parameters(self) -> pd.DataFrame:
        """The simulated participants' own models, one row per field (columns participant,
        condition, role, name, value, text); empty when every participant shared the protocol's."""
        if not self.db.execute("SELECT 1 FROM sqlite_master WHERE name = 'parameters'").fetchone():
            return pd.DataFrame(columns=["participant", "condition", "role", "name", "value", "text"])
        return self._frame("SELECT * FROM parameters ORDER BY participant, condition, role, rowid")

    def simulations(self) -> pd.DataFrame:
        """The simulations that wrote this file (columns started, seconds, episodes, git_commit);
        empty for a file made before the log existed, or by live sessions only."""
        if not self.db.execute("SELECT 1 FROM sqlite_master WHERE name = 'simulations'").fetchone():
            return pd.DataFrame(columns=["started", "seconds", "episodes", "git_commit"])
        return self._frame("SELECT * FROM simulations ORDER BY started")

    def episodes(self) -> pd.DataFrame:
        """Long format: one row per episode, with its run's participant, condition and stage."""
        return self._frame(
            "SELECT r.participant, r.condition, r.position, r.stage, r.stage_index, r.run, r.spawn_key,"
            " e.episode, e.episode_return, e.length, e.corrections, e.terminated"
            " FROM episodes e JOIN runs r USING (run_id)"
            " ORDER BY r.participant, r.condition, r.stage_index, r.run, e.episode")

    def events(self) -> pd.DataFrame:
        """Long format: one row per input event, with its run's participant, condition and stage."""
        return self._frame(
            "SELECT r.participant, r.condition, r.stage, r.run, v.run_id, v.episode, v.step, v.time, v.device,"
            " v.name, v.kind FROM events v JOIN runs r USING (run_id)"
            " ORDER BY v.run_id, v.episode, v.time")

    def metrics(self) -> pd.DataFrame:
        """Long format: one row per measure of an episode, with its run's participant and condition."""
        return self._frame(
            "SELECT r.participant, r.condition, r.stage, r.run, m.episode, m.name, m.value"
            " FROM metrics m JOIN runs r USING (run_id) ORDER BY m.run_id, m.episode, m.name")

    def timing(self) -> pd.DataFrame:
        """One row per live episode: its control period, late steps, largest lateness and jitter."""
        return self._frame("SELECT * FROM timing ORDER BY run_id, episode")

    def run_ids(self) -> dict[tuple, int]:
        """Every registered run's id, by spawn key."""
        return {tuple(json.loads(k)): i for i, k in self.db.execute("SELECT run_id, spawn_key FROM runs")}

    def run_events(self, run_id: int) -> dict[int, list[InputEvent]]:
        """A run's input events by episode, in the order they were polled."""
        out: dict[int, list[InputEvent]] = {}
        for episode, *event in self.db.execute("SELECT episode, step, time, device, name, kind FROM events"
                                               " WHERE run_id = ? ORDER BY episode, rowid", (run_id,)):
            out.setdefault(episode, []).append(InputEvent(*event))
        return out

    def add_session(self, participant: str, participant_index: int, session: int, label: str,
                    condition_order: list[str], paced: bool) -> int:
        """Record the start of a live session; returns its id."""
        with self._writing("record the session"):
            cursor = self.db.execute(
                "INSERT INTO sessions (participant, participant_index, session, label, condition_order, paced,"
                " started, status) VALUES (?, ?, ?, ?, ?, ?, ?, 'running')",
                (participant, participant_index, session, label, json.dumps(condition_order), int(paced), _now()))
        return cursor.lastrowid

    def set_session_status(self, session_id: int, status: str) -> None:
        """``finished`` or ``aborted`` ends a session now; ``running`` resumes it."""
        with self._writing("record the session's status"):
            if status == "running":
                self.db.execute("UPDATE sessions SET status = 'running', ended = NULL, resumed = resumed + 1"
                                " WHERE session_id = ?", (session_id,))
            else:
                self.db.execute("UPDATE sessions SET status = ?, ended = ? WHERE session_id = ?",
                                (status, _now(), session_id))

    def sessions(self) -> pd.DataFrame:
        """One row per live session, in the order they started."""
        return self._frame("SELECT * FROM sessions ORDER BY session_id")

    def trace(self, run_id: int, episode: int) -> dict[str, np.ndarray]:
        row = self.db.execute("SELECT data FROM traces WHERE run_id = ? AND episode = ?", (run_id, episode)).fetchone()
        if row is None:
            raise StoreError(f"{self.path}: no trace for run {run_id}, episode {episode}")
        return unpack(row[0])

    def _frame(self, query: str) -> pd.DataFrame:
        """A query's rows as a DataFrame; a file that cannot be read gives a StoreError (one line)."""
        try:
            return pd.read_sql_query(query, self.db)
        except (sqlite3.DatabaseError, pd.errors.DatabaseError) as err:
            raise StoreError(f"{self.path}: cannot be read ({err})") from None

    @contextmanager
    def _writing(self, what: str):
        """Commit on success; on failure (of a write or of the commit itself) roll back and say
        what could not be written, and why."""
        self.db.execute("BEGIN IMMEDIATE")
        try:
            yield
            self.db.execute("COMMIT")
        except sqlite3.DatabaseError as error:
            if self.db.in_transaction:  # SQLite may already have rolled back, as on a full disk
                self.db.execute("ROLLBACK")
            if isinstance(error, sqlite3.OperationalError) and "full" in str(error):
                raise StoreError(f"{self.path}: the disk is full, could not {what}; every episode recorded "
                                 "before is intact. Free space and run again with --resume") from error
            raise StoreError(f"{self.path}: could not {what}: {error}") from error
        except BaseException:
            if self.db.in_transaction:
                self.db.execute("ROLLBACK")
            raise


def _same_trace(record: EpisodeRecord, row: tuple | None) -> bool:
    """Whether an episode's trace, as simulated again, is the one recorded (``row``: stride, data)."""
    if record.trace is None or row is None:
        return record.trace is None and row is None
    recorded = unpack(row[1])
    return (row[0] == record.trace_stride and recorded.keys() == record.trace.keys()
            and all(recorded[k].dtype == v.dtype and np.array_equal(recorded[k], v) for k, v in record.trace.items()))


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


#: The first 16 bytes of every SQLite 3 database file.
SQLITE_HEADER = b"SQLite format 3\x00"

#: The tables of a study file.
TABLES = frozenset(part.split("(")[0].split()[-1] for part in SCHEMA.split(";") if "CREATE TABLE" in part)


def check_study_file(path: Path) -> None:
    """Refuse what is not a study file of this schema, with one line, without changing it.

    The file's first bytes must be SQLite's; its tables are then read through a connection that
    cannot write. Where the database has a write-ahead log beside it (a study being written, or
    one whose writer was stopped), the log is read too (SQLite's read-only mode); otherwise the
    main file is read as it is (``immutable``), so that not even a shared-memory file is made
    beside a database of another application.
    """
    if path.is_dir():
        raise StoreError(f"{path} is a folder, not a study file")
    try:
        with open(path, "rb") as file:
            header = file.read(100)
    except FileNotFoundError:
        raise StoreError(f"{path}: no such study file") from None
    except OSError as err:
        raise StoreError(f"{path}: cannot be read: {err.strerror or err}") from None
    if header[: len(SQLITE_HEADER)] != SQLITE_HEADER:
        raise StoreError(f"{path}: not a study file (not an SQLite database)")
    logged = header[18] == 2 and Path(f"{path}-wal").exists()  # the file format's write version 2: WAL
    try:
        db = sqlite3.connect(f"{path.resolve().as_uri()}?{'mode=ro' if logged else 'immutable=1'}", uri=True)
        try:
            tables = {name for (name,) in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
            missing = sorted(TABLES - tables)
            version = db.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone() if not missing else None
        finally:
            db.close()
    except sqlite3.DatabaseError as err:
        raise StoreError(f"{path}: not a study file ({err})") from None
    if missing:
        raise StoreError(f"{path}: not a study file (it has no {', '.join(missing)} table{'s' * (len(missing) > 1)})")
    if version is None or version[0] != str(SCHEMA_VERSION):
        found = "no schema version" if version is None else f"schema version {version[0]}"
        raise StoreError(f"{path}: {found}; this coach-study reads study files of schema version {SCHEMA_VERSION}")


def set_aside(path: Path) -> Path:
    """Move a study file (with its WAL companions) out of the way, to ``<name>.replaced-<time>``;
    nothing is deleted. Refused for a file that is not a study file, and while a process writes it."""
    check_study_file(path)
    lock = _writer_lock(path)
    try:
        stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
        target = path.with_name(f"{path.name}.replaced-{stamp}")
        for suffix in ("", "-wal", "-shm"):
            source = Path(f"{path}{suffix}")
            if source.exists():
                os.rename(source, f"{target}{suffix}")
        return target
    finally:
        lock.release()


def _writer_lock(path: Path) -> Lock:
    """This process's lock on writing the study file ``path`` (the file ``<path>.lock``)."""
    lock = Lock(path.with_name(f"{path.name}.lock"))
    try:
        lock.acquire()
    except LockHeld as held:
        raise StoreError(f"{path}: another process is writing this study: {held}; wait for it to end, "
                         "or stop it") from None
    except OSError as err:
        raise StoreError(f"{path}: cannot write in {path.parent}: {err.strerror or err}") from None
    return lock


def _build(path: Path, meta: dict[str, str]) -> None:
    """Write the schema and ``meta`` into a temporary file beside ``path``, then link it into place."""
    building = path.with_name(f".{path.name}.creating")
    building.unlink(missing_ok=True)  # left by a creation that was killed; this process holds the lock
    try:
        db = sqlite3.connect(building, isolation_level=None)
        try:
            db.execute("BEGIN")
            for statement in SCHEMA.split(";")[:-1]:
                db.execute(statement)
            db.executemany("INSERT INTO meta VALUES (?, ?)", [("schema_version", str(SCHEMA_VERSION)), *sorted(meta.items())])
            db.execute("COMMIT")
        finally:
            db.close()
        os.link(building, path)  # never over a file that appeared meanwhile
        sync_folder(path.parent)
    except FileExistsError:
        raise StoreError(f"{path} already exists; resume it with --resume, or choose another --out") from None
    except sqlite3.DatabaseError as err:
        raise StoreError(f"{path}: could not create the study file: {_reason(err)}") from None
    except OSError as err:
        raise StoreError(f"{path}: could not create the study file: {err.strerror or err}") from None
    finally:
        building.unlink(missing_ok=True)


def _reason(err: Exception) -> str:
    return "the disk is full" if "full" in str(err) else str(err)


def _connect(path: Path) -> sqlite3.Connection:
    """A connection that writes: WAL journal, every commit synced to disk."""
    db = sqlite3.connect(path, isolation_level=None)
    db.execute("PRAGMA journal_mode = WAL")
    db.execute("PRAGMA synchronous = FULL")
    db.execute("PRAGMA foreign_keys = ON")
    return db


def _connect_to_read(path: Path) -> sqlite3.Connection:
    """A connection that cannot write. In a folder this process cannot write, where SQLite could
    not make the WAL's shared-memory file, and where no writer can be, the file is read as it is."""
    uri = path.resolve().as_uri()
    try:
        db = sqlite3.connect(f"{uri}?mode=ro", uri=True)
        db.execute("SELECT 1 FROM meta LIMIT 1")
        return db
    except sqlite3.OperationalError:
        if os.access(path.parent, os.W_OK):
            raise
        return sqlite3.connect(f"{uri}?immutable=1", uri=True)
