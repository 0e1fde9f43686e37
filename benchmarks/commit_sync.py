"""What ``synchronous = FULL`` costs the study file: commit times, FULL against NORMAL.

A batch of ``--runs`` COACH runs on Cart-Pole (simulated teachers, 1,000-step episodes) is
simulated once in memory, keeping each commit as the batch hands it over (the episodes that end
in the same step); the same commits are then written into fresh study files, in turns, with
SQLite's ``synchronous = FULL`` (the study file's: the write-ahead log is synced at every commit)
and ``NORMAL`` (synced only at checkpoints). Run by hand:

    python benchmarks/commit_sync.py [--runs 50] [--episodes 10] [--repeat 3] [--dir DIR]

prints, per mode, the commits' median and mean milliseconds and their sum, against the batch's
simulation time. The files are made in ``DIR`` (default: a temporary folder in the current
one), so that they are on the disk a study would be on: on a tmpfs a sync costs nothing.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from study.interfaces import EpisodeRecord
from study.protocol.files import parse
from study.protocol.plan import build_plan
from study.running import build_batch
from study.store import Store

QUICK = (Path(__file__).parents[1] / "protocols" / "example-quick.toml").read_text()


def commits(runs: int, episodes: int) -> tuple[list[list[EpisodeRecord]], float]:
    """The commits of one batch of ``runs`` COACH runs, in order, and the seconds it simulated."""
    text = QUICK.replace("simulated = 4", f"simulated = {(runs + 1) // 2}").replace("episodes = 20", f"episodes = {episodes}")
    protocol = parse(text)
    jobs = [j for j in build_plan(protocol) if j.condition == "coach"][:runs]
    batch = build_batch(protocol, jobs, list(range(1, len(jobs) + 1)), snapshot_every=protocol.record.snapshot_every)
    out: list[list[EpisodeRecord]] = []
    started = time.perf_counter()
    try:
        batch.run(out.append)
    finally:
        batch.close()
    return out, time.perf_counter() - started


def write(folder: Path, groups: list[list[EpisodeRecord]], mode: str, jobs: list) -> list[float]:
    """Seconds of each commit of ``groups`` into a new study file with ``synchronous = mode``."""
    path = folder / f"{mode}-{time.monotonic_ns()}.sqlite"
    store = Store.create(path, {})
    try:
        store.add_runs(jobs)
        store.db.execute(f"PRAGMA synchronous = {mode}")
        seconds = []
        for group in groups:
            started = time.perf_counter()
            store.commit(group)
            seconds.append(time.perf_counter() - started)
        return seconds
    finally:
        store.close()
        for suffix in ("", "-wal", "-shm", ".lock"):
            Path(f"{path}{suffix}").unlink(missing_ok=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=50)
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--dir", type=Path, default=None)
    args = parser.parse_args()
    groups, simulated = commits(args.runs, args.episodes)
    text = QUICK.replace("simulated = 4", f"simulated = {(args.runs + 1) // 2}")
    jobs = [j for j in build_plan(parse(text)) if j.condition == "coach"][: args.runs]
    records = sum(len(g) for g in groups)
    print(f"{args.runs} runs of Cart-Pole, {records} episodes in {len(groups)} commits, simulated in {simulated:.1f} s")
    times: dict[str, list[float]] = {"FULL": [], "NORMAL": []}
    with tempfile.TemporaryDirectory(dir=args.dir or Path.cwd(), prefix=".commit-sync-") as folder:
        for _ in range(args.repeat):
            for mode in times:
                times[mode] += write(Path(folder), groups, mode, jobs)
    print("| synchronous | median ms a commit | mean ms a commit | commits' seconds a batch | share of the batch's simulation |")
    print("|---|---|---|---|---|")
    for mode, seconds in times.items():
        total = sum(seconds) / args.repeat
        print(f"| {mode} | {1e3 * statistics.median(seconds):.2f} | {1e3 * statistics.mean(seconds):.2f} | {total:.2f} | "
              f"{total / simulated:.1%} |")


if __name__ == "__main__":
    main()
