"""Digests of shipped protocols' records at --scale quick, to catch any change of the code that
changes what a study records.

The digests in ``data/quick_records.json`` were made from the study files that the code before
the compiled kernels, the snapshot codec and ``snapshot_every`` (commit ec4f0b7) wrote for
today's protocol files, on each machine the file lists; ``study compare`` found every shipped
protocol's records identical before and after (README, "Speed"). A digest is the sha256 of a table's rows in key order,
blobs as their arrays' names, dtypes, shapes and bytes, snapshots at the episodes that
``snapshot_every = 10`` keeps, so the codec and the snapshots kept do not enter it. The records
are numpy's arithmetic on this machine's CPU (its vectorised exponential, for one): elsewhere
they differ in the last bits (the two machines listed differ in most protocols' snapshots), so
each machine's digests say what they were made on, and the test runs only where one matches.
To add a machine, simulate the protocols at --scale quick into FOLDER with commit ec4f0b7's
code and today's protocol files, then run ``python tests/golden.py FOLDER``.
"""

import hashlib
import json
import platform
import sqlite3
import sys
from pathlib import Path

import numpy as np

from study.compare import KEYS
from study.store import unpack

DIGESTS = Path(__file__).parent / "data" / "quick_records.json"


def made_on() -> dict[str, str]:
    """What the records' arithmetic depends on: numpy's version, the machine and its SIMD features."""
    from numpy._core._multiarray_umath import __cpu_features__

    return {"numpy": np.__version__, "machine": platform.machine(),
            "simd": " ".join(name for name, found in __cpu_features__.items() if found)}


def golden() -> dict[str, dict[str, str]] | None:
    """This machine's digests of each protocol, or None where they were not made here."""
    machines = json.loads(DIGESTS.read_text())["machines"]
    return next((m["protocols"] for m in machines if m["made_on"] == made_on()), None)


def digests(path: Path) -> dict[str, str]:
    """Each table of records' digest (see the module's text)."""
    db = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True)
    try:
        planned = dict(db.execute("SELECT run_id, episodes_planned FROM runs"))
        out = {}
        for table, keys in KEYS.items():
            named = keys[:2] if table == "events" else keys
            try:
                rows = db.execute(f"SELECT * FROM {table} ORDER BY {', '.join(named)}, rowid").fetchall()
            except sqlite3.OperationalError:  # a table an older file does not have
                rows = []
            if table == "snapshots":
                rows = [r for r in rows if (r[1] + 1) % 10 == 0 or r[1] + 1 == planned[r[0]]]
            sha = hashlib.sha256()
            for row in rows:
                for cell in row:
                    sha.update(_cell(cell))
            out[table] = sha.hexdigest()
        return out
    finally:
        db.close()


def _cell(cell) -> bytes:
    if not isinstance(cell, bytes):
        return repr(cell).encode() + b"\0"
    return b"".join(f"{name}:{a.dtype.str}:{a.shape}:".encode() + np.ascontiguousarray(a).tobytes()
                    for name, a in sorted(unpack(cell).items())) + b"\0"


def add_this_machine(folder: Path) -> None:
    """Add (or replace) this machine's digests, made from FOLDER's quick-scale study files."""
    machines = json.loads(DIGESTS.read_text())["machines"]
    protocols = {name: digests(folder / f"{name}-quick.sqlite") for name in sorted(machines[0]["protocols"])}
    kept = [m for m in machines if m["made_on"] != made_on()]
    text = json.dumps({"machines": [*kept, {"made_on": made_on(), "protocols": protocols}]}, indent=1)
    DIGESTS.write_text(text + "\n")


if __name__ == "__main__":
    add_this_machine(Path(sys.argv[1]))
