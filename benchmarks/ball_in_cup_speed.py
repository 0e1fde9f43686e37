"""Roll-outs per second of ball in a cup, and what share of that time is Bullet's own stepping.

A roll-out is the scripted catch (:func:`tasks.ball_in_cup.paths.scripted_catch`) for the task's
``max_steps`` control steps, on a world of B runs stepped together: inverse kinematics, motors,
the string and the reward included. The same world's clients are then stepped bare, the same
number of ``stepSimulation`` calls and nothing else, in this one process, so the ratio (ours ÷
bare) compares like with like on whatever machine runs it. Run by hand:

    python benchmarks/ball_in_cup_speed.py [--seconds 3.0] [--batches 1 4 16]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from tasks.ball_in_cup import BallInCup
from tasks.ball_in_cup.engine import BallInCupWorld
from tasks.ball_in_cup.paths import scripted_catch


def rollouts(world: BallInCupWorld) -> int:
    """One roll-out of every run; returns how many roll-outs that was."""
    steps = world.task.max_steps
    path = scripted_catch(np.arange(1, steps + 1) * world.task.dt)
    for run in range(len(world.arms)):
        world.reset(run, np.random.default_rng(run))
    for offset in path:
        world.step(np.tile(offset, (len(world.arms), 1)))
    return len(world.arms)


def bare(world: BallInCupWorld) -> int:
    """As many ``stepSimulation`` calls on each client as :func:`rollouts` makes, and nothing else."""
    import pybullet as p

    for _ in range(world.task.max_steps * world.constants.substeps):
        for client in world.clients:
            p.stepSimulation(physicsClientId=client)
    return len(world.arms)


def rate(work, world: BallInCupWorld, seconds: float) -> float:
    """Roll-outs per second of ``work(world)``, best of three rounds of ``seconds / 3``."""
    best = 0.0
    for _ in range(3):
        n, start = 0, time.perf_counter()
        while (elapsed := time.perf_counter() - start) < seconds / 3:
            n += work(world)
        best = max(best, n / elapsed)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0, help="timing per batch size and kind")
    parser.add_argument("--batches", type=int, nargs="+", default=[1, 4, 16])
    args = parser.parse_args()
    task = BallInCup()
    print(f"roll-outs of {task.max_steps} control steps ({task.max_steps * task.dt:.1f} s simulated)")
    print(f"{'B':>4}  {'roll-outs/s':>12}  {'bare stepSimulation (roll-outs/s)':>34}  {'ours / bare':>11}")
    for batch in args.batches:
        with task.world(batch) as world:
            ours = rate(rollouts, world, args.seconds)
            engine = rate(bare, world, args.seconds)
        print(f"{batch:>4}  {ours:>12.2f}  {engine:>34.2f}  {ours / engine:>11.2f}")


if __name__ == "__main__":
    main()
