"""Ball in a cup (thesis 5.5.3): the reward (5.8)-(5.9) and the string against hand computations,
the scripted catch and the still arm in pybullet, the hanging ball against a pendulum, the cups'
sizes as the engine has them, exact save, restore, repeat and batch; the task as the platform
steps it, its drawing frame and view; and Figure 5.19's protocol seeded and resumed after SIGKILL."""

import os
import signal
import subprocess
import sys
import time
from functools import cache
from pathlib import Path

import numpy as np
import pybullet as p
import pytest
from records import committed, episode_table

from study.participants.teachers import EffectorTeacher
from study.protocol.files import load
from study.protocol.plan import build_plan
from study.protocol.scale import scaled
from study.running.assembly import build_participants
from tasks.ball_in_cup import BallInCup, BallInCupConstants
from tasks.ball_in_cup.engine import AXIS, BALL, CUP_LINK, RIM
from tasks.ball_in_cup.model import (
    catch_reward,
    cost,
    episode_reward,
    height_reward,
    inside_cup,
    string_force,
)
from tasks.ball_in_cup.paths import minimum_jerk, scripted_catch, still
from tasks.ball_in_cup.view import BALL_COLOUR, project
from tasks.world import world as world_of

C = BallInCupConstants()
#: 1.6 s: the scripted catch's ball is in the cup from 0.9 s and settles on its bottom.
STEPS = 80


def times(steps=STEPS):
    return np.arange(1, steps + 1) * C.control_period


def run(world, offsets):
    """Step ``world`` along rim offsets of shape (T, B, 3); returns the states (T + 1, B, 20) and
    the rewards (T, B)."""
    states, rewards = [world.states], []
    for offset in offsets:
        reward, _ = world.step(offset)
        states.append(world.states)
        rewards.append(reward)
    return np.array(states), np.array(rewards)


@cache
def rollout(cup: str, path: str):
    """One roll-out of ``STEPS`` steps alone in its world, along the named path: (states, rewards)."""
    task = BallInCup(BallInCupConstants(cup=cup), max_steps=STEPS)
    with task.world(1) as world:
        return run(world, {"catch": scripted_catch, "still": still}[path](times())[:, None])


def ends_inside(states):
    last = states[-1]
    return inside_cup(last[:, BALL], last[:, RIM], last[:, AXIS], C)


# The reward and the string, by hand.


def test_the_catch_reward_is_gaussian_in_the_horizontal_offset():
    assert catch_reward(np.array([0.03, 0.04]), 100.0) == pytest.approx(np.exp(-100 * 0.05**2))
    assert catch_reward(np.zeros(2), 100.0) == 1.0


def straight(z, x=0.0):
    """Samples of a ball at heights ``z`` above a rim at the origin, x metres aside: (T, 1, 3) twice."""
    ball = np.stack([np.full_like(z, x), np.zeros_like(z), z], axis=-1)[:, None]
    return ball, np.zeros_like(ball)


def test_the_first_downward_pass_through_the_rims_plane_is_t_c():
    ball, rim = straight(np.array([-0.4, 0.1, -0.1, 0.1, -0.1]), x=0.03)
    ball[3:, 0, 0] = 0.0  # the second pass, through the centre, comes too late
    assert episode_reward(ball, rim, C)[0] == pytest.approx(np.exp(-100 * 0.03**2))


def test_the_crossing_is_interpolated_between_samples():
    ball, rim = straight(np.array([0.01, -0.03]))
    ball[:, 0, 0] = [0.0, 0.04]  # a quarter of the way down it is 1 cm aside
    assert episode_reward(ball, rim, C)[0] == pytest.approx(np.exp(-100 * 0.01**2))


def test_a_ball_that_never_rises_above_the_rim_earns_its_height_over_the_string_and_cup():
    ball, rim = straight(np.array([-0.4, -0.3, -0.1, -0.2]))
    assert episode_reward(ball, rim, C)[0] == pytest.approx(-0.1 / 0.4) == height_reward(-0.1, C)
    assert cost(episode_reward(ball, rim, C))[0] == pytest.approx(0.25)


def test_a_ball_above_the_rim_at_the_end_earns_nothing():
    ball, rim = straight(np.array([-0.4, 0.05, 0.1]))
    assert episode_reward(ball, rim, C)[0] == 0.0


def test_the_string_holds_a_hanging_ball_against_gravity_and_never_pushes():
    anchor, still_velocity = np.zeros(3), np.zeros(3)
    hanging = np.array([0.0, 0.0, -C.string_length])
    assert string_force(hanging, still_velocity, anchor, still_velocity, C) == pytest.approx([0, 0, C.ball_mass * C.gravity])
    inwards = np.array([0.0, 0.0, 3.0])
    assert np.all(string_force(hanging, inwards, anchor, still_velocity, C) == 0)
    slack = np.array([0.0, 0.0, -0.2])
    assert np.all(string_force(slack, still_velocity, anchor, still_velocity, C) == 0)


def test_a_taut_string_stops_a_ball_moving_away():
    hanging, away = np.array([0.0, 0.0, -C.string_length]), np.array([0.0, 0.0, -2.0])
    force = string_force(hanging, away, np.zeros(3), np.zeros(3), C)
    after = away + (force / C.ball_mass - [0, 0, C.gravity]) * C.substep
    assert after == pytest.approx(np.zeros(3), abs=1e-12)


# The world.


def test_the_scripted_catch_lands_the_ball_in_the_big_cup():
    states, rewards = rollout("big", "catch")
    assert np.count_nonzero(rewards) == 1  # (5.8), once: the ball passed the rim going down
    assert rewards.sum() > 0.99  # within 1 cm of the rim's centre (exp(-α·0.01²) = 0.990)
    assert ends_inside(states)[0]
    assert cost(rewards.sum()) < -0.99


def test_the_scripted_catch_lands_the_ball_in_the_small_cup_too():
    states, rewards = rollout("small", "catch")
    assert rewards.sum() > 0.99 and ends_inside(states)[0]


def test_a_still_arm_does_not_catch_and_earns_minus_one():
    states, rewards = rollout("big", "still")
    assert np.all(rewards[:-1] == 0)  # no (5.8): the ball never passed the rim
    assert rewards[-1, 0] == pytest.approx(-1.0, abs=1e-6)  # (5.9) at its hanging rest
    assert not ends_inside(states)[0]
    assert cost(rewards.sum()) == pytest.approx(1.0, abs=1e-6)


def test_the_rewards_a_world_pays_sum_to_the_models_episode_reward():
    for path in ("catch", "still"):
        states, rewards = rollout("big", path)
        expected = episode_reward(states[:, :, BALL], states[:, :, RIM], C)
        assert rewards.sum(axis=0) == pytest.approx(expected, abs=1e-12)


def test_a_still_arm_holds_the_cup_upright_with_the_ball_hanging_the_strings_length_below():
    states, _ = rollout("big", "still")
    assert np.abs(states[:, 0, AXIS] - [0, 0, 1]).max() < 1e-6
    below = states[:, 0, RIM] - states[:, 0, BALL]
    assert np.abs(below[:, 2] - (C.string_length + C.cup_height)).max() < 1e-5  # m
    assert np.abs(below[:, :2]).max() < 1e-5


def test_the_hanging_ball_swings_with_a_simple_pendulums_period():
    steps = 150
    with BallInCup(max_steps=steps).world(1) as world:
        p.resetBaseVelocity(world.balls[0], [0.1, 0.0, 0.0], physicsClientId=world.clients[0])  # a 3° swing
        states, _ = run(world, np.zeros((steps, 1, 3)))
    aside = (states[:, 0, BALL] - states[:, 0, RIM])[1:, 0]  # from the first step on, clear of the start's 0
    k = np.flatnonzero(np.sign(aside[:-1]) != np.sign(aside[1:]))
    crossings = (k + aside[k] / (aside[k] - aside[k + 1])) * C.control_period  # every half period
    assert len(crossings) >= 4
    assert np.diff(crossings).mean() == pytest.approx(np.pi * np.sqrt(C.string_length / C.gravity), rel=1e-3)


def test_the_cup_follows_a_path_upright_and_ends_where_it_is_asked():
    offset = np.array([0.1, 0.05, -0.1])
    with BallInCup(max_steps=25).world(1) as world:
        states, _ = run(world, minimum_jerk(times(25), [(0.3, offset)])[:, None])  # 0.15 m in 0.3 s
        target = world.home + offset
    assert np.linalg.norm(states[-1, 0, RIM] - target) < 1e-3  # m, 0.2 s after the move
    assert np.degrees(np.arccos(states[:, 0, AXIS][:, 2])).max() < 0.5


def test_the_small_cups_opening_is_1_3_balls_wide_and_the_big_ones_2():
    for cup, ratio in (("big", 2.0), ("small", 1.3)):
        with BallInCup(BallInCupConstants(cup=cup)).world(1) as world:
            client = world.clients[0]
            (_, _, _, (ball_radius, *_), *_), = p.getCollisionShapeData(world.balls[0], -1, physicsClientId=client)
            walls = [shape for shape in p.getCollisionShapeData(world.arms[0], CUP_LINK, physicsClientId=client)
                     if shape[2] == p.GEOM_BOX]
        thickness = walls[0][3][0]
        inner = [np.hypot(*shape[5][:2]) - thickness / 2 for shape in walls]
        assert len(walls) == C.cup_wall_boxes
        assert np.allclose(inner, ratio * ball_radius, atol=1e-9)  # each box's inner face, from the cup's axis


def test_a_restored_world_replays_bit_for_bit_in_flight_and_in_the_cup():
    offsets = np.stack([scripted_catch(times()), still(times())], axis=1)
    with BallInCup(max_steps=STEPS).world(2) as world:
        for cut in (20, 48):  # the ball in flight; the ball rolling on the cup's bottom
            for r in range(2):
                world.reset(r, np.random.default_rng(0))
            run(world, offsets[:cut])
            saved = world.save(0)
            expected_states, expected_rewards = (part[:, :1] for part in run(world, offsets[cut:]))
            world.restore(0, saved)  # its ball was lying in the cup: no contact may carry over
            world.restore(1, saved)  # into the other run's client, after its own roll-out
            states, rewards = run(world, offsets[cut:, :1].repeat(2, axis=1))
            for r in range(2):
                assert np.array_equal(states[:, r : r + 1], expected_states)
                assert np.array_equal(rewards[:, r : r + 1], expected_rewards)


def test_two_worlds_with_the_same_inputs_give_identical_states():
    states, rewards = rollout("big", "catch")
    with BallInCup(max_steps=STEPS).world(1) as world:
        again = run(world, scripted_catch(times())[:, None])
    assert np.array_equal(again[0], states) and np.array_equal(again[1], rewards)


def test_a_batch_steps_each_run_as_it_would_step_alone():
    late = scripted_catch(times() - 0.2)  # the catch, 0.2 s later
    paths = np.stack([scripted_catch(times()), still(times()), late], axis=1)
    with BallInCup(max_steps=STEPS).world(3) as world:
        batch = run(world, paths)
    for r in range(3):
        with BallInCup(max_steps=STEPS).world(1) as world:
            alone = run(world, paths[:, r : r + 1])
        assert np.array_equal(batch[0][:, r : r + 1], alone[0]) and np.array_equal(batch[1][:, r : r + 1], alone[1])


def test_an_unknown_cup_is_refused_with_the_valid_ones():
    with pytest.raises(ValueError, match="'big', 'small'"):
        BallInCupConstants(cup="medium")


# The task, as the platform steps it.


def test_the_oracle_through_the_tasks_interface_catches_and_a_policy_of_zeros_holds_still():
    task = BallInCup(max_steps=STEPS)
    returns = {}
    for name, policy in (("oracle", task.oracle), ("zeros", lambda obs: np.zeros((len(obs), 3)))):
        with world_of(task, 1) as world:
            world.reset(0, np.random.default_rng(0))
            returns[name] = sum(world.step(policy(world.observe()))[0][0] for _ in range(STEPS))
    assert returns["oracle"] > 0.99  # the scripted catch, through the phase and the offset
    assert returns["zeros"] == pytest.approx(-1.0, abs=1e-6)


def test_the_phase_runs_from_0_to_1_over_a_roll_out_and_the_reference_is_the_oracle_at_each_step():
    task = BallInCup(max_steps=STEPS)
    with task.world(1) as world:
        phases = [world.observe()[0, 0]]
        for _ in range(STEPS - 1):
            world.step(np.zeros((1, 3)))
            phases.append(world.observe()[0, 0])
    assert np.allclose(phases, np.linspace(0, 1, STEPS), rtol=0, atol=1e-12)
    assert np.array_equal(task.reference, task.oracle(task.demonstration_obs))
    assert np.array_equal(task.reference, scripted_catch(times()))


def test_the_teacher_watches_the_rim_against_the_scripted_catch_at_the_same_moment():
    task = BallInCup(max_steps=STEPS)
    misses = {"same moment": [], "its target": []}
    with task.world(1) as world:
        for _ in range(STEPS):
            obs = world.observe()
            assert np.array_equal(task.effector(obs), world.states[:, RIM] - world.home)
            misses["same moment"].append(np.abs(task.effector(obs) - task.reference_effector(obs)).max())
            misses["its target"].append(np.abs(task.effector(obs) - task.oracle(obs)).max())
            world.step(task.oracle(obs))
    # Following the catch, the rim is within a centimetre of where the catch has it on average, nearer
    # than to the target of the step it is about to take: the teacher compares like moments.
    assert np.mean(misses["same moment"]) < 0.015 < np.mean(misses["its target"])
    protocol = load(PROTOCOL).protocol
    coach = next(j for j in build_plan(protocol) if j.condition == "coach" and j.stage == "teaching")
    assert isinstance(build_participants(protocol, protocol.conditions[1], task, [coach]), EffectorTeacher)


def test_a_drawn_demonstration_is_the_cups_path_in_the_side_view():
    task, size = BallInCup(), (640, 480)
    offsets = np.array([[0.1, 0.0, -0.2], [-0.3, 0.0, 0.3], [0.0, 0.0, 0.0]])
    pixels = task.to_pixels(offsets, size)
    assert pixels[2].tolist() == [320, 240]  # rest, at the centre
    assert pixels[1].tolist() == [320 - 240, 0]  # the reach's corner, back and up, at the top
    assert np.allclose(task.from_pixels(pixels, size), offsets, rtol=0, atol=1e-12)


def test_the_view_draws_the_ball_where_the_state_puts_it():
    import pygame

    task = BallInCup()
    with task.world(1) as world:
        state = world.states[0]
    surface = pygame.Surface((400, 200))
    task.draw(surface, state)
    x, y = project(state[BALL], (0, 0, 200, 200), 0).astype(int)
    assert tuple(surface.get_at((int(x), int(y))))[:3] == BALL_COLOUR


PROTOCOL = Path(__file__).parents[1] / "protocols" / "ch5-fig5-19-ball-in-cup-demo.toml"


def test_the_ball_in_cup_protocol_at_quick_scale_is_seeded_and_a_sigkill_then_resume_gives_its_records(tmp_path):
    """Three seeded simulations of Figure 5.19's protocol at --scale quick, two of them at once:
    an uninterrupted one, and one killed a quarter of the way and resumed, then a second
    uninterrupted one beside the resume. All three give the same records."""
    command = [sys.executable, "-m", "study.cli", "simulate", str(PROTOCOL), "--scale", "quick", "--no-progress"]
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parents[1])}
    name = "ch5-fig5-19-ball-in-cup-demo-quick.sqlite"
    planned = sum(j.episodes for j in build_plan(scaled(load(PROTOCOL).protocol, "quick")))
    first = subprocess.Popen(command + ["--out", str(tmp_path / "first")], env=env)
    killed = subprocess.Popen(command + ["--out", str(tmp_path / "killed")], env=env)
    deadline = time.monotonic() + 300
    while committed(tmp_path / "killed" / name) < planned // 4 and time.monotonic() < deadline and killed.poll() is None:
        time.sleep(0.05)
    killed.send_signal(signal.SIGKILL)
    killed.wait()
    partial, _ = episode_table(tmp_path / "killed" / name)
    assert 0 < len(partial) < planned, "the kill must land in the middle of the run"
    second = subprocess.Popen(command + ["--out", str(tmp_path / "second")], env=env)
    subprocess.run(command + ["--out", str(tmp_path / "killed"), "--resume"], env=env, check=True)
    assert first.wait() == 0 and second.wait() == 0
    resumed, *uninterrupted = (episode_table(tmp_path / out / name) for out in ("killed", "first", "second"))
    assert len(uninterrupted[0][0]) == planned
    assert uninterrupted[0] == uninterrupted[1] == resumed
    assert set(partial) <= set(resumed[0])  # nothing committed before the kill was lost or changed
