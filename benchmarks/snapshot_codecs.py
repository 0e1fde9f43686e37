"""Codecs of the study file's snapshots, on the bicycle's real ones: time to pack, time to unpack, size.

Run by hand:

    python benchmarks/snapshot_codecs.py [STUDY_FILE] [--repeat 15]

Without a study file it first records the bicycle protocol at quick scale with one participant
in a temporary folder (about 40 s); a file of any protocol will do. It reads the snapshot of the
last episode of each condition's first run (the learner's state: continuous SARSA's 77,175
weights, COACH's w and v, the tabular Q) and one trace, and prints a markdown table per state:
each codec's milliseconds to pack and to unpack (the best of ``--repeat``), its size, and the
ratios against ``np.savez_compressed``, the codec of study files before (zip deflate, level 6),
measured in the same process. ``shuffle`` rows byte-shuffle the arrays first
(:func:`study.store.shuffle`); the ``study.store.pack`` row is the codec the study file uses.
"""

from __future__ import annotations

import argparse
import io
import sqlite3
import tempfile
import time
import zlib
from collections.abc import Callable
from pathlib import Path

import numpy as np
import zstandard

from study.protocol.files import load
from study.running import simulate
from study.store import pack, shuffle, unpack, unshuffle

BICYCLE = Path(__file__).parents[1] / "protocols" / "ch3-fig3-11-bicycle.toml"
Arrays = dict[str, np.ndarray]


def npz(arrays: Arrays, compressed: bool) -> bytes:
    buffer = io.BytesIO()
    (np.savez_compressed if compressed else np.savez)(buffer, **arrays)
    return buffer.getvalue()


def from_npz(blob: bytes) -> Arrays:
    with np.load(io.BytesIO(blob)) as data:
        return {k: data[k] for k in data.files}


def zstd(level: int) -> Callable[[bytes], bytes]:
    return lambda data: zstandard.ZstdCompressor(level=level).compress(data)


def unzstd(blob: bytes) -> bytes:
    return zstandard.ZstdDecompressor().decompress(blob)


def codecs() -> dict[str, tuple[Callable[[Arrays], bytes], Callable[[bytes], Arrays]]]:
    """Name -> (pack, unpack); the first is the baseline."""
    out = {"np.savez_compressed (before)": (lambda a: npz(a, True), from_npz),
           "raw: np.savez": (lambda a: npz(a, False), from_npz)}
    for level in (1, 6):
        out[f"zlib {level} of np.savez"] = (lambda a, level=level: zlib.compress(npz(a, False), level),
                                            lambda b: from_npz(zlib.decompress(b)))
    for level in (1, 3, 9, 19):
        out[f"zstd {level} of np.savez"] = (lambda a, level=level: zstd(level)(npz(a, False)),
                                            lambda b: from_npz(unzstd(b)))
    out["shuffle, zlib 6"] = (lambda a: zlib.compress(shuffle(a), 6), lambda b: unshuffle(zlib.decompress(b)))
    for level in (1, 3, 9):
        out[f"shuffle, zstd {level}"] = (lambda a, level=level: zstd(level)(shuffle(a)), lambda b: unshuffle(unzstd(b)))
    out["study.store.pack"] = (pack, unpack)
    return out


def best(repeat: int, work: Callable[[], object]) -> tuple[float, object]:
    """The shortest of ``repeat`` timings of ``work()`` in ms, and its result."""
    times = []
    for _ in range(repeat):
        started = time.perf_counter()
        result = work()
        times.append(time.perf_counter() - started)
    return 1e3 * min(times), result


def measure(arrays: Arrays, repeat: int) -> list[tuple[str, float, float, int]]:
    """(codec, ms to pack, ms to unpack, bytes) for each codec; every one gives the arrays back."""
    rows = []
    for name, (encode, decode) in codecs().items():
        pack_ms, blob = best(repeat, lambda: encode(arrays))
        unpack_ms, back = best(repeat, lambda: decode(blob))
        assert back.keys() == arrays.keys() and all(np.array_equal(back[k], arrays[k]) for k in arrays), name
        rows.append((name, pack_ms, unpack_ms, len(blob)))
    return rows


def table(title: str, rows: list[tuple[str, float, float, int]]) -> str:
    _, pack0, unpack0, size0 = rows[0]
    lines = [f"### {title}", "",
             "| codec | pack ms | unpack ms | bytes | pack ÷ before | unpack ÷ before | size ÷ before |",
             "|---|---|---|---|---|---|---|"]
    lines += [f"| {name} | {p:.2f} | {u:.2f} | {size:,} | {p / pack0:.3f} | {u / unpack0:.3f} | {size / size0:.3f} |"
              for name, p, u, size in rows]
    return "\n".join(lines)


def states(path: Path) -> dict[str, Arrays]:
    """The snapshot of the last episode of each condition's first run, and the first trace."""
    db = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True)
    try:
        out = {}
        for condition, run_id in db.execute("SELECT condition, MIN(run_id) FROM runs GROUP BY condition ORDER BY 2"):
            row = db.execute("SELECT episode, state FROM snapshots WHERE run_id = ? ORDER BY episode DESC LIMIT 1",
                             (run_id,)).fetchone()
            if row is not None and unpack(row[1]):
                out[f"{condition} snapshot, episode {row[0] + 1} of run {run_id}"] = unpack(row[1])
        trace = db.execute("SELECT run_id, episode, data FROM traces ORDER BY length(data) DESC LIMIT 1").fetchone()
        if trace is not None:
            out[f"the largest trace (run {trace[0]}, episode {trace[1] + 1})"] = unpack(trace[2])
        return out
    finally:
        db.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("study", nargs="?", type=Path, help="a study file (default: the bicycle at quick scale, made now)")
    parser.add_argument("--repeat", type=int, default=15)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        path = args.study or simulate(load(BICYCLE), folder, participants=1, progress=False, scale="quick")
        for title, arrays in states(path).items():
            raw = sum(a.nbytes for a in arrays.values())
            print(table(f"{title}: {', '.join(f'{k} {a.dtype}{list(a.shape)}' for k, a in arrays.items())}, "
                        f"{raw:,} bytes", measure(arrays, args.repeat)), end="\n\n")


if __name__ == "__main__":
    main()
