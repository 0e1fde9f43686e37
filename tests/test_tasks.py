"""The tasks against Gymnasium's reference implementations, their oracles, and their views."""

import warnings

import gymnasium as gym
import numpy as np
import pygame
import pytest
from gymnasium.envs.classic_control.cartpole import CartPoleEnv
from gymnasium.envs.classic_control.continuous_mountain_car import (
    Continuous_MountainCarEnv,
)
from gymnasium.utils.env_checker import check_env

import tasks.gym_adapter
from tasks import make_task
from tasks.cartpole import CartPole, CartPoleConstants
from tasks.mountaincar import MountainCar


def test_cartpole_matches_gymnasium_cartpole_v1():
    reference = CartPoleEnv()
    ours = CartPole(constants=CartPoleConstants())  # Gymnasium's constants are our defaults
    rng = np.random.default_rng(3)
    for episode in range(5):
        reference.reset(seed=episode)
        state = reference.state[None, :].copy()
        for _ in range(500):
            action = int(rng.integers(2))
            _, _, terminated, _, _ = reference.step(action)
            state = ours.step(state, np.array([[2.0 * action - 1.0]]))
            np.testing.assert_allclose(state[0], reference.state, rtol=0, atol=1e-12)
            assert ours.terminated(state)[0] == terminated
            if terminated:
                break


def cartpole_step_in_numpy(c, state, action):
    """The Euler step as numpy evaluates Gymnasium's expressions: the compiled step's reference."""
    x, x_dot, theta, theta_dot = state.T
    force = c.force_mag * np.clip(action[:, 0], -1.0, 1.0)
    cos, sin = np.cos(theta), np.sin(theta)
    temp = (force + c.polemass_length * theta_dot**2 * sin) / c.total_mass
    theta_acc = (c.gravity * sin - cos * temp) / (c.half_length * (4.0 / 3.0 - c.pole_mass * cos**2 / c.total_mass))
    x_acc = temp - c.polemass_length * theta_acc * cos / c.total_mass
    return np.stack((x + c.tau * x_dot, x_dot + c.tau * x_acc, theta + c.tau * theta_dot,
                     theta_dot + c.tau * theta_acc), axis=1)


@pytest.mark.parametrize("runs", [1, 7, 50, 1000])
def test_the_compiled_cartpole_step_equals_numpys_to_the_bit(runs):
    rng = np.random.default_rng(runs)
    task = CartPole(constants=CartPoleConstants())
    state = rng.normal(0, [1.0, 2.0, 0.3, 3.0], (runs, 4))
    action = rng.uniform(-2, 2, (runs, 1))  # beyond ±1 too: clipped alike
    for _ in range(200):
        ours, reference = task.step(state, action), cartpole_step_in_numpy(task.constants, state, action)
        assert np.array_equal(ours, reference)
        state, action = ours, rng.uniform(-2, 2, (runs, 1))
    with np.errstate(invalid="ignore"):
        nan = np.array([[np.nan]] * runs)
        assert np.array_equal(task.step(state, nan), cartpole_step_in_numpy(task.constants, state, nan), equal_nan=True)


def test_mountaincar_matches_gymnasium_continuous():
    reference = Continuous_MountainCarEnv()
    ours = MountainCar()
    rng = np.random.default_rng(4)
    for episode in range(5):
        reference.reset(seed=episode)
        state = reference.state[None, :].astype(np.float64)
        for _ in range(400):
            action = rng.uniform(-1, 1, size=1).astype(np.float32)
            _, _, terminated, _, _ = reference.step(action)
            state = ours.step(state, action[None, :].astype(np.float64))
            # Gymnasium keeps this state in float32; ours is float64.
            np.testing.assert_allclose(state[0], reference.state, rtol=0, atol=1e-5)
            assert ours.terminated(state)[0] == terminated
            if terminated:
                break


@pytest.mark.parametrize("env_id", sorted(tasks.gym_adapter.ENVIRONMENTS))
def test_gymnasium_adapter_passes_env_checker(env_id):
    env = gym.make(env_id, render_mode="rgb_array").unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env)


@pytest.mark.parametrize("name", ["cartpole", "mountaincar"])
def test_batched_dynamics_agree_with_the_adapter(name):
    task = make_task(name)
    envs = [tasks.gym_adapter.TaskEnv(name) for _ in range(3)]
    obs = np.stack([env.reset(seed=i)[0] for i, env in enumerate(envs)])
    rng = np.random.default_rng(0)
    for _ in range(50):
        actions = rng.uniform(-1, 1, size=(3, 1))
        batch = task.step(obs, actions)
        single = np.stack([env.step(a)[0] for env, a in zip(envs, actions)])
        np.testing.assert_array_equal(batch, single)
        obs = batch


def test_cartpole_episode_ends_where_the_thesis_says():
    task = make_task("cartpole")
    fallen = np.array([[0.0, 0.0, np.deg2rad(12.1), 0.0], [2.41, 0.0, 0.0, 0.0], [2.39, 0.0, np.deg2rad(11.9), 0.0]])
    assert task.terminated(fallen).tolist() == [True, True, False]
    assert task.max_steps == 5000


@pytest.mark.parametrize("name", ["cartpole", "cartpole-centred"])
def test_cartpole_oracle_balances_for_5000_steps(name):
    task = make_task(name)
    state = task.initial_state(np.random.default_rng(1), 50)
    for _ in range(task.max_steps):
        state = task.step(state, task.oracle(state))
        assert not task.terminated(state).any()
    assert np.abs(state[:, 0]).max() < 0.1  # and it keeps the cart centred


def test_centred_variant_cost_is_sum_of_abs_position_minus_one():
    task = make_task("cartpole-centred")
    state = task.initial_state(np.random.default_rng(0), 2)
    assert np.array_equal(state, np.zeros((2, 4)))
    s = np.array([[0.5, 0, 0, 0], [-1.5, 0, 0, 0]])
    cost = np.abs(s[:, 0]) - 1
    np.testing.assert_allclose(task.reward(s, np.zeros((2, 1)), s), -cost)


def test_mountaincar_oracle_reaches_the_goal_and_reward_counts_steps():
    task = make_task("mountaincar")
    state = task.initial_state(np.random.default_rng(2), 100)
    steps = np.zeros(100, dtype=int)
    done = np.zeros(100, dtype=bool)
    for _ in range(task.max_steps):
        steps += ~done
        state = task.step(state, task.oracle(state))
        done |= task.terminated(state)
    assert done.all() and steps.max() < 200
    assert np.array_equal(task.reward(state, np.zeros((100, 1)), state), -np.ones(100))


def test_speed_factor_shortens_the_control_period():
    from tasks import control_period

    assert control_period(make_task("cartpole", speed=5.0)) == pytest.approx(0.004)


def test_unknown_task_lists_the_valid_ones():
    with pytest.raises(ValueError, match="valid tasks are"):
        make_task("cartpol")


def test_cartpole_draw_shows_the_pole_where_the_state_puts_it():
    task = make_task("cartpole")
    surface = pygame.Surface((600, 400))
    task.draw(surface, np.array([1.2, 0.0, 0.0, 0.0]))
    pixels = pygame.surfarray.array3d(surface)
    pole = np.all(pixels == (202, 152, 101), axis=-1)
    columns = np.flatnonzero(pole.any(axis=1))
    assert columns.mean() == pytest.approx(300 + 1.2 * 600 / 4.8, abs=4)  # an upright pole above the cart
    task.draw(surface, np.array([-1.2, 0.0, 0.0, 0.0]))
    columns = np.flatnonzero(np.all(pygame.surfarray.array3d(surface) == (202, 152, 101), axis=-1).any(axis=1))
    assert columns.mean() == pytest.approx(300 - 1.2 * 600 / 4.8, abs=4)


def test_mountaincar_draw_moves_the_car():
    task = make_task("mountaincar")
    surface = pygame.Surface((600, 400))
    task.draw(surface, np.array([-1.0, 0.0]))
    left = pygame.surfarray.array3d(surface).copy()
    task.draw(surface, np.array([0.3, 0.0]))
    right = pygame.surfarray.array3d(surface)
    car_left = np.flatnonzero(np.all(left == (40, 40, 40), axis=-1).any(axis=1)).mean()
    car_right = np.flatnonzero(np.all(right == (40, 40, 40), axis=-1).any(axis=1)).mean()
    assert car_left < 150 < 350 < car_right
