"""One PI^BB-CMA iteration (10 roll-outs) on the centred Cart-Pole, against bare batched stepping.

An iteration is Figure 4.3's PI^BB-CMA condition (protocols/ch4-fig4-3-cartpole-ps.toml: a
linear policy over 256 RBF features, 10 roll-outs per update) run for 10 episodes through the
runner, roll-outs, features, policy, update, costs and traces included, for B runs at once. The
same task is then stepped bare, random actions and nothing else, for as many run-steps, in this
one process, so the ratio (the iteration's time per run-step ÷ bare stepping's) compares like
with like on whatever machine runs it. Run by hand:

    python benchmarks/policy_search_speed.py [--batches 1 10 50]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from study.protocol.files import load
from study.protocol.plan import build_plan
from study.running import build_batch

PROTOCOL = Path(__file__).parents[1] / "protocols" / "ch4-fig4-3-cartpole-ps.toml"
ROLLOUTS = 10  # one PI^BB-CMA update (4.4)


def iteration(batch: int) -> tuple[float, int]:
    """Seconds for one iteration of ``batch`` runs, and the run-steps it took."""
    protocol = load(PROTOCOL).protocol
    jobs = [j for j in build_plan(protocol, 1) if j.condition == "pibb-cma"][:batch]
    runner = build_batch(protocol, jobs, list(range(len(jobs))))
    runner.planned = np.full(len(jobs), ROLLOUTS)
    steps = []
    start = time.perf_counter()
    runner.run(lambda records: steps.extend(r.length for r in records))
    return time.perf_counter() - start, sum(steps)


def bare(batch: int, run_steps: int) -> float:
    """Seconds to step ``batch`` runs of the task bare for ``run_steps`` run-steps in all."""
    protocol = load(PROTOCOL).protocol
    jobs = [j for j in build_plan(protocol, 1) if j.condition == "pibb-cma"][:batch]
    world = build_batch(protocol, jobs, list(range(len(jobs)))).world
    rng = np.random.default_rng(0)
    for run in range(batch):
        world.reset(run, rng)
    low, high = world.task.action_low, world.task.action_high
    start = time.perf_counter()
    for _ in range(run_steps // batch):
        _, terminal = world.step(rng.uniform(low, high, size=(batch, len(low))))
        for run in np.flatnonzero(terminal):
            world.reset(run, rng)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--batches", type=int, nargs="+", default=[1, 10, 50], help="runs stepped together")
    args = parser.parse_args()
    print(f"{'B':>4} {'iteration s':>12} {'run-steps':>10} {'bare s':>9} {'ratio':>7}")
    for batch in args.batches:
        seconds, steps = min((iteration(batch) for _ in range(3)), key=lambda t: t[0] / t[1])
        reference = min(bare(batch, steps) for _ in range(3))
        print(f"{batch:>4} {seconds:>12.3f} {steps:>10,} {reference:>9.3f} {seconds / reference:>7.1f}")
    print("ratio: the iteration's time ÷ bare stepping's for as many run-steps; 1 would be no cost above "
          "the dynamics.")


if __name__ == "__main__":
    main()
