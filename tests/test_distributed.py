"""Simulations on a Dask cluster (--workers, --scheduler): the records of a serial simulation,
table by table, whatever the workers and whatever befalls them."""

import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import psutil
import pytest
from distributed import WorkerPlugin
from records import committed, evaluated, every_table

import study.running
from study.cli import main
from study.protocol.files import ProtocolFile, parse
from study.protocol.plan import build_plan
from study.running import simulate
from study.running.batch import DivergedError
from study.running.distributed import (
    LIBRARIES,
    ClusterError,
    cluster,
    code_fingerprint,
    run_span,
    span_length,
)
from tasks.cartpole import CartPole

ROOT = Path(__file__).parents[1]
PROTOCOLS = ROOT / "protocols"
QUICK = (PROTOCOLS / "example-quick.toml").read_text()
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}

#: Three conditions, each a practice and a teaching stage: 3 participants, so that a group of 2
#: workers is cut into tasks of 1 and 2 runs, and teaching runs of 25 episodes, three spans each
#: (10, 10 and 5 episodes) that regroup as their runs finish.
STAGES = (QUICK.replace("episodes = 20", "episodes = 25").replace("simulated = 4", "simulated = 3")
          .replace("max_steps = 1000", "max_steps = 400")
          .replace('[[stages]]\nkind = "teaching"', '[[stages]]\nkind = "practice"\nepisodes = 3\n\n'
                                                    '[[stages]]\nkind = "teaching"'))

#: Groups that start from others' records: an evaluation of each teaching run's final policy
#: (dribbling in 3-D), demonstrations before a learner (pybullet), a teacher that follows the
#: policy an earlier condition learned (the hybrids of chapter 4).
DEPENDENT = {
    "evaluation": evaluated(14, participants=3),
    "demonstrations": ((PROTOCOLS / "example-letters.toml").read_text()
                       .replace('symbol = "a"', 'symbol = "a"\nmax_steps = 40')),
    "followed-policy": ((PROTOCOLS / "ch4-fig4-5-hybrids-eta20.toml").read_text().replace("runs = 50", "runs = 2")
                        .replace("episodes = 500", "episodes = 12").replace("simulated = 20", "simulated = 2")
                        .replace("advised_episodes = 50", "advised_episodes = 5")
                        .replace("final_window = 50", "final_window = 5").replace("max_steps = 5000", "max_steps = 100")),
}


@pytest.fixture(scope="module")
def client():
    """A local cluster of 2 worker processes, shared by the tests of this file."""
    with cluster(workers=2) as client:
        yield client


def tables_of(text, out, **kwargs):
    return every_table(simulate(ProtocolFile(text, "p.toml"), out, progress=False, **kwargs))


def test_a_quick_study_on_2_workers_records_what_a_serial_one_does(tmp_path):
    args = ["simulate", str(PROTOCOLS / "example-quick.toml"), "--scale", "quick", "--no-progress"]
    assert main(args + ["--out", str(tmp_path / "serial")]) == 0
    assert main(args + ["--out", str(tmp_path / "workers"), "--workers", "2"]) == 0
    serial, workers = (every_table(tmp_path / out / "example-quick-quick.sqlite") for out in ("serial", "workers"))
    assert len(serial["episodes"]) == 3 * 3 * 4 and len(serial["traces"]) == 3 * 3 * 4
    assert workers == serial


def test_several_conditions_and_stages_over_several_spans_record_what_a_serial_study_does(client, tmp_path):
    plan = build_plan(parse(STAGES))
    assert {j.stage for j in plan} == {"practice", "teaching"} and span_length(10) == 10
    assert max(j.episodes for j in plan) > 2 * span_length(10)  # three spans
    serial = tables_of(STAGES, tmp_path / "serial")
    assert len(serial["episodes"]) == sum(j.episodes for j in plan)
    assert tables_of(STAGES, tmp_path / "workers", client=client) == serial


def test_the_scheduler_of_a_running_cluster_records_what_a_serial_study_does(client, tmp_path):
    protocol = tmp_path / "p.toml"
    protocol.write_text(STAGES.replace("episodes = 25", "episodes = 12"))
    args = ["simulate", str(protocol), "--no-progress"]
    assert main(args + ["--out", str(tmp_path / "serial")]) == 0
    assert main(args + ["--out", str(tmp_path / "cluster"), "--scheduler", client.scheduler.address]) == 0
    assert every_table(tmp_path / "cluster" / "example-quick.sqlite") == every_table(tmp_path / "serial" /
                                                                                     "example-quick.sqlite")


@pytest.mark.parametrize("kind", DEPENDENT)
def test_groups_that_start_from_others_records_record_what_a_serial_study_does(kind, client, tmp_path):
    text = DEPENDENT[kind]
    serial = tables_of(text, tmp_path / "serial")
    assert len(serial["episodes"]) == sum(j.episodes for j in build_plan(parse(text)))
    assert kind != "evaluation" or len(serial["metrics"]) > 0
    assert tables_of(text, tmp_path / "workers", client=client) == serial


class KillOnce(WorkerPlugin):
    """Kills its worker's process (SIGKILL) as a task starts executing there, after that worker
    has finished one, once on the whole cluster: the first worker to get there makes ``flag``."""

    name = "kill-once"

    def __init__(self, flag: str):
        self.flag, self.finished = flag, 0

    def transition(self, key, start, finish, **kwargs):
        if finish == "memory":
            self.finished += 1
        elif finish == "executing" and self.finished:
            try:
                os.close(os.open(self.flag, os.O_CREAT | os.O_EXCL))
            except FileExistsError:
                return
            os.kill(os.getpid(), signal.SIGKILL)


def test_a_worker_killed_in_mid_task_loses_nothing_and_writes_nothing_twice(client, tmp_path):
    serial = tables_of(STAGES, tmp_path / "serial")
    flag = tmp_path / "killed"
    before = set(client.nthreads())
    client.register_plugin(KillOnce(str(flag)))
    try:
        workers = tables_of(STAGES, tmp_path / "workers", client=client)
    finally:
        client.unregister_worker_plugin(KillOnce.name)
    assert flag.exists(), "a worker was killed as it began a task"
    assert before - set(client.nthreads()), "the killed worker left the cluster (its nanny started another)"
    assert workers == serial


def nan_beyond(limit: float):
    """Cart-Pole's reward, not a number once the cart is further than ``limit`` from the centre:
    a run diverges at a step of its own, however it is batched."""
    reward = CartPole.reward

    def diverging(self, state, action, next_state):
        return np.where(np.abs(next_state[..., 0]) > limit, np.nan, reward(self, state, action, next_state))
    diverging.original = reward
    return diverging


class Diverging(WorkerPlugin):
    """Cart-Pole diverges on the workers (:func:`nan_beyond`) while the plugin is registered."""

    name = "diverging"

    def setup(self, worker):
        CartPole.reward = nan_beyond(2.0)

    def teardown(self, worker):
        CartPole.reward = CartPole.reward.original


def test_a_diverged_run_stops_the_study_with_its_earlier_episodes_recorded_as_serially(client, monkeypatch, tmp_path):
    monkeypatch.setattr(CartPole, "reward", nan_beyond(2.0))
    with pytest.raises(DivergedError):
        simulate(ProtocolFile(STAGES, "p.toml"), tmp_path / "serial", progress=False)
    serial = {row[:2]: row for row in every_table(tmp_path / "serial" / "example-quick.sqlite")["episodes"]}
    client.register_plugin(Diverging())
    try:
        with pytest.raises(DivergedError) as diverged:
            simulate(ProtocolFile(STAGES, "p.toml"), tmp_path / "workers", progress=False, client=client)
    finally:
        client.unregister_worker_plugin(Diverging.name)
    workers = {row[:2]: row for row in every_table(tmp_path / "workers" / "example-quick.sqlite")["episodes"]}
    run, episode = map(int, re.match(r"run (\d+), episode (\d+):", str(diverged.value)).groups())
    assert {e for r, e in workers if r == run} == set(range(episode - 1))  # every earlier episode of the run
    assert all(serial[key] == row for key, row in workers.items() if key in serial)  # the same numbers
    assert len(set(serial) & set(workers)) > 0


def test_workers_that_run_other_code_are_refused_before_anything_is_written(client, monkeypatch, capsys, tmp_path):
    monkeypatch.setattr("study.running.distributed.LIBRARIES", (*LIBRARIES, "pandas"))  # this process differs
    code_fingerprint.cache_clear()
    try:
        assert main(["simulate", str(PROTOCOLS / "example-quick.toml"), "--out", str(tmp_path / "out"),
                     "--scheduler", client.scheduler.address]) == 1
        with pytest.raises(ClusterError, match="runs other code or libraries than this process"):  # a worker that
            client.submit(run_span, code_fingerprint(), None, [], [], [], [], None, {}, pure=False).result()  # joins later
    finally:
        code_fingerprint.cache_clear()
    assert capsys.readouterr().err.splitlines() == [
        f"error: the Dask worker at {min(client.nthreads())} runs other code or libraries than this process (the "
        "study and tasks packages, Python, numpy, scipy, numba, pybullet, gymnasium, dtaidistance, pandas): install "
        "the same on every machine"]
    assert not (tmp_path / "out").exists()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_scheduler_nobody_answers_at_fails_with_one_line_and_writes_no_study_file(tmp_path):
    address = f"tcp://127.0.0.1:{free_port()}"
    result = subprocess.run([sys.executable, "-m", "study.cli", "simulate", str(PROTOCOLS / "example-quick.toml"),
                             "--out", str(tmp_path / "out"), "--scheduler", address], env=ENV, capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 1
    assert result.stderr.splitlines() == [f"error: cannot reach the Dask scheduler at {address}: Timed out trying "
                                          f"to connect to {address} after 5 s"]
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("given", ["0", "-2", "two"])
def test_workers_must_be_a_whole_number_from_1(given, tmp_path, capsys):
    assert main(["simulate", str(PROTOCOLS / "example-quick.toml"), "--out", str(tmp_path), "--workers", given]) == 1
    assert capsys.readouterr().err.splitlines() == [
        f"error: --workers: expected a whole number of worker processes, at least 1, got {given!r}"]
    assert list(tmp_path.iterdir()) == []


class Stop(Exception):
    pass


@pytest.mark.parametrize("where", ["workers", "scheduler"])
def test_reproduce_and_the_chapter_commands_simulate_on_the_cluster_asked_for(where, client, monkeypatch, tmp_path):
    seen = []

    def spy(*args, client=None, **kwargs):
        seen.append((client.scheduler.address, sum(client.nthreads().values())))
        raise Stop

    monkeypatch.setattr(study.running, "simulate", spy)
    option = ["--workers", "2"] if where == "workers" else ["--scheduler", client.scheduler.address]
    for command in (["reproduce", "--chapter", "4"], ["chapter3"]):
        with pytest.raises(Stop):
            main([*command, "--scale", "quick", "--out", str(tmp_path), "--no-progress", *option])
    assert [threads for _, threads in seen] == [2, 2]
    if where == "scheduler":
        assert [address for address, _ in seen] == [client.scheduler.address] * 2
    else:  # a cluster of its own
        assert client.scheduler.address not in [address for address, _ in seen]


@pytest.mark.parametrize("resumed", ["serially", "on 2 workers"])
def test_a_distributed_study_killed_midway_resumes_to_the_records_of_an_uninterrupted_one(resumed, tmp_path):
    protocol = tmp_path / "p.toml"
    protocol.write_text(STAGES)
    command = [sys.executable, "-m", "study.cli", "simulate", str(protocol), "--no-progress"]
    killed = tmp_path / "killed"
    process = subprocess.Popen(command + ["--out", str(killed), "--workers", "2"], env=ENV)
    study_file = killed / "example-quick.sqlite"
    planned = sum(j.episodes for j in build_plan(parse(STAGES)))
    deadline = time.monotonic() + 120
    while committed(study_file) < planned // 3 and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.05)
    workers = psutil.Process(process.pid).children(recursive=True)
    process.send_signal(signal.SIGKILL)
    process.wait()
    partial = every_table(study_file)["episodes"]
    assert 0 < len(partial) < planned, "the kill must land in the middle of the study"
    _, alive = psutil.wait_procs(workers, timeout=30)
    assert len(workers) >= 2 and alive == []  # the workers ended with their client
    again = ["--workers", "2"] if resumed == "on 2 workers" else []
    subprocess.run(command + ["--out", str(killed), "--resume", *again], env=ENV, check=True)
    assert main(["simulate", str(protocol), "--no-progress", "--out", str(tmp_path / "whole")]) == 0
    resumed_tables, whole = every_table(study_file), every_table(tmp_path / "whole" / "example-quick.sqlite")
    assert len(whole["episodes"]) == planned
    assert resumed_tables == whole
    assert set(partial) <= set(resumed_tables["episodes"])  # nothing committed before the kill was lost or changed


def test_ctrl_c_stops_a_study_on_local_workers_with_one_line(tmp_path):
    protocol = tmp_path / "p.toml"
    # Minutes of work, so that it is still running when stopped however loaded the machine
    protocol.write_text(STAGES.replace("episodes = 25", "episodes = 400").replace("max_steps = 400", "max_steps = 1000"))
    command = ["simulate", str(protocol), "--no-progress", "--out", str(tmp_path), "--workers", "2"]
    process = subprocess.Popen([sys.executable, "-m", "study.cli", *command], env=ENV, stderr=subprocess.PIPE, text=True,
                               start_new_session=True)  # a group of its own, as a terminal's foreground job
    deadline = time.monotonic() + 120
    while committed(tmp_path / "example-quick.sqlite") == 0 and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.05)
    workers = psutil.Process(process.pid).children(recursive=True)
    os.killpg(process.pid, signal.SIGINT)  # what Ctrl-C sends: to the client and its workers
    _, err = process.communicate(timeout=120)
    assert process.returncode == 130
    assert err.strip().splitlines() == [f"interrupted: every finished episode is recorded; continue with: study "
                                        f"{' '.join(command)} --resume"]
    assert psutil.wait_procs(workers, timeout=30)[1] == []
