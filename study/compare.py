"""Two study files' records compared table by table: are they the same study?

The records are what a simulation or a session decides: the planned runs, the episodes, their
traces and snapshots, the input events, the task's metrics and the participants' drawn
parameters. Not compared: ``meta`` (the commit, the versions, when the file was made), the
simulations' log and the sessions' and live timing's wall-clock times, which differ between any
two runs of the same study. Blobs are compared as the arrays they hold, so a file that packs
them as npz and one that packs them with zstd hold the same records; snapshots are compared at
the episodes both files keep (``snapshot_every`` decides which a file keeps).
"""

from __future__ import annotations

import sqlite3
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from study.store import Store, unpack

#: The tables of records, each with the columns that name a row.
KEYS = {
    "runs": ("run_id",),
    "episodes": ("run_id", "episode"),
    "traces": ("run_id", "episode"),
    "snapshots": ("run_id", "episode"),
    "events": ("run_id", "episode", "event"),  # an event's place in its episode, counted from 0
    "metrics": ("run_id", "episode", "name"),
    "parameters": ("participant", "condition", "role", "name"),
}


@dataclass(frozen=True)
class TableComparison:
    """One table of two study files.

    Attributes
    ----------
    table : str
    rows : (int, int)
        The rows each file holds.
    compared : int
        The rows compared: every row for the tables both must hold alike; for snapshots, those
        of the episodes both files keep.
    difference : str or None
        Where the first difference is, in words; None where the table is identical.
    """

    table: str
    rows: tuple[int, int]
    compared: int
    difference: str | None

    def describe(self) -> str:
        counts = f"{self.rows[0]:,} rows" if self.rows[0] == self.rows[1] else f"{self.rows[0]:,} and {self.rows[1]:,} rows"
        if self.table == "snapshots" and self.rows[0] != self.rows[1]:
            counts += f", {self.compared:,} at the episodes both keep"
        verdict = "identical" if self.difference is None else f"DIFFERS: {self.difference}"
        return f"{self.table:<11} {verdict} ({counts})"


def compare(first: Path, second: Path) -> list[TableComparison]:
    """Every table of records of two study files, compared (see the module's text)."""
    a, b = Store.open(first), Store.open(second)
    try:
        runs = _run_names(a.db)
        return [_compare_table(table, a.db, b.db, runs) for table in KEYS]
    finally:
        a.close()
        b.close()


def _compare_table(table: str, a: sqlite3.Connection, b: sqlite3.Connection, runs: dict[int, str]) -> TableComparison:
    rows_a, rows_b = _rows(a, table), _rows(b, table)
    keys = KEYS[table]
    counts = (len(rows_a), len(rows_b))
    if table == "snapshots":  # each file keeps its own episodes' snapshots
        shared = sorted(rows_a.keys() & rows_b.keys())
    else:
        missing = sorted(rows_a.keys() ^ rows_b.keys())
        if missing:
            holder = "the first" if missing[0] in rows_a else "the second"
            return TableComparison(table, counts, 0, f"only {holder} holds {_name(keys, missing[0], runs)}")
        shared = sorted(rows_a)
    for key in shared:
        columns = [name for name, x, y in zip(rows_a[key].keys(), rows_a[key].values(), rows_b[key].values())
                   if not _same(x, y)]
        if columns:
            return TableComparison(table, counts, len(shared), f"{_name(keys, key, runs)}: {', '.join(columns)}")
    return TableComparison(table, counts, len(shared), None)


def _rows(db: sqlite3.Connection, table: str) -> dict[tuple, dict]:
    """The table's rows by their key; none for a table the file does not have (an older file's)."""
    keys = KEYS[table]
    named = keys[:2] if table == "events" else keys
    try:
        cursor = db.execute(f"SELECT {', '.join(named)}, * FROM {table} ORDER BY rowid")
    except sqlite3.OperationalError:  # no such table
        return {}
    names = [d[0] for d in cursor.description][len(named):]
    rows, events = {}, Counter()
    for row in cursor:
        key = row[: len(named)]
        if table == "events":
            key, events[key] = (*key, events[key]), events[key] + 1
        rows[key] = dict(zip(names, row[len(named):]))
    return rows


def _same(x, y) -> bool:
    """Whether two cells hold the same record: equal values, or blobs of equal arrays."""
    if x == y:
        return True
    if not (isinstance(x, bytes) and isinstance(y, bytes)):
        return False
    u, v = unpack(x), unpack(y)
    return u.keys() == v.keys() and all(u[k].dtype == v[k].dtype and u[k].shape == v[k].shape
                                        and np.array_equal(u[k], v[k], equal_nan=u[k].dtype.kind in "fc") for k in u)


def _run_names(db: sqlite3.Connection) -> dict[int, str]:
    """Each run's participant, condition, stage and run, to say where a difference is."""
    return {run_id: f"{participant}, {condition}, {stage}, run {run}" for run_id, participant, condition, stage, run
            in db.execute("SELECT run_id, participant, condition, stage, run FROM runs")}


def _name(keys: tuple[str, ...], key: tuple, runs: dict[int, str]) -> str:
    """A row's key in words: ``run 3 (sub-02, coach, teaching, run 0), episode 4``."""
    parts = []
    for column, value in zip(keys, key):
        if column == "run_id":
            parts.append(f"run {value}" + (f" ({runs[value]})" if value in runs else ""))
        elif column == "event":
            parts.append(f"event {value + 1}")
        else:
            parts.append(f"{column} {value}")
    return ", ".join(parts)
