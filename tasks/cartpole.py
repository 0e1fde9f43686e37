"""Cart-Pole with a continuous force, as the thesis uses it (sections 3.3.2, 3.3.5 and 4.4.1).

A pole is hinged on a cart that moves along a track; the agent pushes the cart.

============  ===========================  =============================
index         observation                  range
============  ===========================  =============================
0             cart position x (m)          episode ends beyond ±2.4
1             cart velocity ẋ (m/s)        unbounded
2             pole angle θ (rad), 0 = up   episode ends beyond ±12°
3             pole angular velocity (rad/s) unbounded
============  ===========================  =============================

Action: a in [-1, 1], the force F = 10·a newtons (positive pushes right), as in the thesis
group's continuous Cart-Pole (rperezdattari/COACH-gym).

Reward: +1 per step, so the return counts the steps balanced; 5,000 is the optimum (3.3.2).
The chapter-4 variant ``cartpole-centred`` (:class:`CentredCartPole`) instead has the cost
C = Σ_t (|x_t| - 1) (4.4.1); its reward is the negated cost term, 1 - |x_t|, and it starts
centred and upright.

Start: every state variable drawn from U(-0.05, 0.05), as in Gymnasium.

Episode end: the pole passes ±12° or the cart leaves ±2.4 m (Sutton & Barto's and Gymnasium's
thresholds), or 5,000 steps.

Dynamics: the equations of Barto, Sutton & Anderson (1983) with Euler steps of τ = 0.02 s,
exactly as Gymnasium's ``CartPole-v1`` integrates them, so that with Gymnasium's constants and
a = ±1 both give the same states.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, ClassVar

import numba
import numpy as np
from scipy.linalg import solve_discrete_are

from tasks.base import (
    FeatureGrid,
    FeedbackKey,
    LearningDefaults,
    OperationKey,
    evenly_spaced,
)


@dataclass(frozen=True)
class CartPoleConstants:
    """Physical constants, with units. Defaults are Gymnasium's CartPole-v1."""

    gravity: float = 9.8  # m/s²
    cart_mass: float = 1.0  # kg
    pole_mass: float = 0.1  # kg
    half_length: float = 0.5  # m, half the pole's length
    force_mag: float = 10.0  # N for a = 1
    tau: float = 0.02  # s between state updates
    x_threshold: float = 2.4  # m
    theta_threshold: float = 12 * 2 * np.pi / 360  # rad

    @property
    def total_mass(self) -> float:
        return self.cart_mass + self.pole_mass

    @property
    def polemass_length(self) -> float:
        return self.pole_mass * self.half_length


def dynamics(c: CartPoleConstants, state: np.ndarray, action: np.ndarray) -> np.ndarray:
    """One Euler step of the cart-pole.

    Parameters
    ----------
    c : CartPoleConstants
    state : array, shape (B, 4)
        ``(x, ẋ, θ, θ̇)`` per run.
    action : array, shape (B, 1)
        Normalised force, clipped to [-1, 1].

    Returns
    -------
    array, shape (B, 4)
    """
    theta = state[:, 2]
    # numpy's own cos and sin (its vectorised ones may differ from libm's in the last bit); the
    # rest in one compiled loop with the same operations in the same order (Gymnasium's).
    return _euler_step(state, action, np.cos(theta), np.sin(theta), c.force_mag, c.polemass_length,
                       c.total_mass, c.pole_mass, c.half_length, c.gravity, c.tau)


@numba.njit(cache=True)
def _euler_step(state: np.ndarray, action: np.ndarray, cos: np.ndarray, sin: np.ndarray, force_mag: float,
                polemass_length: float, total_mass: float, pole_mass: float, half_length: float, gravity: float,
                tau: float) -> np.ndarray:
    """The Euler step of :func:`dynamics` given the angle's cosines and sines."""
    out = np.empty((len(state), 4))
    for b in range(len(state)):
        x, x_dot, theta, theta_dot = state[b, 0], state[b, 1], state[b, 2], state[b, 3]
        a = action[b, 0]
        force = force_mag * (-1.0 if a < -1.0 else 1.0 if a > 1.0 else a)
        temp = (force + polemass_length * (theta_dot * theta_dot) * sin[b]) / total_mass
        theta_acc = (gravity * sin[b] - cos[b] * temp) / (
            half_length * (4.0 / 3.0 - pole_mass * (cos[b] * cos[b]) / total_mass))
        x_acc = temp - polemass_length * theta_acc * cos[b] / total_mass
        out[b, 0] = x + tau * x_dot
        out[b, 1] = x_dot + tau * x_acc
        out[b, 2] = theta + tau * theta_dot
        out[b, 3] = theta_dot + tau * theta_acc
    return out


def failed(c: CartPoleConstants, state: np.ndarray) -> np.ndarray:
    """True where the pole has fallen or the cart has left the track; shape (B,)."""
    return (np.abs(state[:, 0]) > c.x_threshold) | (np.abs(state[:, 2]) > c.theta_threshold)


def lqr_gain(c: CartPoleConstants, q: np.ndarray, r: float) -> np.ndarray:
    """Discrete-time LQR gain K (shape (1, 4)) for a = -K s about the upright equilibrium.

    The linear model is the Jacobian of :func:`dynamics` itself (central differences), so the
    controller is designed for exactly the Euler map that is simulated.
    """
    eps = 1e-6
    zero = np.zeros((1, 4))
    a_mat = np.empty((4, 4))
    for j in range(4):
        d = np.zeros((1, 4))
        d[0, j] = eps
        a_mat[:, j] = (dynamics(c, zero + d, np.zeros((1, 1))) - dynamics(c, zero - d, np.zeros((1, 1))))[0] / (2 * eps)
    b_mat = ((dynamics(c, zero, np.full((1, 1), eps)) - dynamics(c, zero, np.full((1, 1), -eps)))[0] / (2 * eps))[:, None]
    p = solve_discrete_are(a_mat, b_mat, q, np.array([[r]]))
    return np.linalg.solve(r + b_mat.T @ p @ b_mat, b_mat.T @ p @ a_mat)


#: The features of the linear models, after the thesis group's public COACH code
#: (rperezdattari/COACH-gym, ``linear_RBFs.py``): 4 centres per dimension packed close to upright
#: (x ±1.44 m, ẋ ±0.12 m/s, θ ±0.126 rad, θ̇ ±0.4 rad/s), where the fine corrections of
#: balancing happen; 4⁴ = 256 features (3.3.2, 4.4.1).
#: The keys of a cart pushed along a track: corrections of its force, and the force itself
#: (the inverted wedge's cart has them too).
CART_FEEDBACK_KEYS = (
    FeedbackKey("left", 0, -1, "less force: push the cart more to the left"),
    FeedbackKey("right", 0, +1, "more force: push the cart more to the right"),
)
CART_OPERATION_KEYS = (
    OperationKey("left", 0, -1.0, "push the cart to the left"),
    OperationKey("right", 0, +1.0, "push the cart to the right"),
)
FEATURES = FeatureGrid(evenly_spaced([-1.44, -0.12, -0.126, -0.4], [1.44, 0.12, 0.126, 0.4], [4, 4, 4, 4]))


@dataclass(frozen=True)
class CartPole:
    """The Cart-Pole task. See the module docstring.

    Attributes
    ----------
    constants : CartPoleConstants
    max_steps : int
        Truncation limit; 5,000 in the thesis.
    speed : float
        Live pacing factor; 5 runs the simulation five times faster than real time (3.3.2).
    lqr_q, lqr_r : state and action weights of the oracle's LQR design.
    """

    constants: CartPoleConstants = field(default_factory=CartPoleConstants)
    max_steps: int = 5000
    speed: float = 1.0
    lqr_q: tuple[float, float, float, float] = (1.0, 1.0, 10.0, 1.0)
    lqr_r: float = 1.0

    name = "cartpole"
    return_label = "return (steps balanced)"
    #: Table 3.1's COACH and SARSA(λ) rows for the Cart-Pole (3.3.2).
    defaults: ClassVar[LearningDefaults] = LearningDefaults(FEATURES, params={
        "coach": {"e": (0.5,), "beta": 0.35},
        "sarsa": {"trace_decay": 0.95, "alpha": 0.1, "epsilon": 0.02, "gamma": 0.99},
    })
    state_dim = 4
    obs_dim = 4
    action_dim = 1
    action_names = ("force",)
    action_low = np.array([-1.0])
    action_high = np.array([1.0])
    feedback_keys = CART_FEEDBACK_KEYS
    operation_keys = CART_OPERATION_KEYS
    #: Discrete learners (SARSA, TAMER) choose among full left, none and full right: the classic
    #: task's two pushes of ±10 N (Barto, Sutton & Anderson 1983) plus rest, so that a discrete
    #: agent can hold still near upright as the continuous ones do.
    discrete_actions = np.array([[-1.0], [0.0], [1.0]])

    @property
    def dt(self) -> float:
        return self.constants.tau

    @property
    def obs_high(self) -> np.ndarray:
        """Observation bounds (as Gymnasium's): twice the failure limits, velocities unbounded."""
        c, big = self.constants, float(np.finfo(np.float32).max)
        return np.array([2 * c.x_threshold, big, 2 * c.theta_threshold, big])

    @property
    def obs_low(self) -> np.ndarray:
        return -self.obs_high

    @cached_property
    def gain(self) -> np.ndarray:
        return lqr_gain(self.constants, np.diag(self.lqr_q), self.lqr_r)

    def initial_state(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return rng.uniform(-0.05, 0.05, size=(n, 4))

    def step(self, state: np.ndarray, action: np.ndarray) -> np.ndarray:
        return dynamics(self.constants, state, action)

    def observe(self, state: np.ndarray) -> np.ndarray:
        return state

    def reward(self, state: np.ndarray, action: np.ndarray, next_state: np.ndarray) -> np.ndarray:
        return np.ones(len(state))

    def terminated(self, state: np.ndarray) -> np.ndarray:
        return failed(self.constants, state)

    def oracle(self, obs: np.ndarray) -> np.ndarray:
        """The LQR policy P_T(s) = clip(-K s, -1, 1); shape (B, 1)."""
        return np.clip(-obs @ self.gain.T, -1.0, 1.0)

    def draw(self, surface: Any, state: np.ndarray) -> None:
        """Draw one run's state (shape (4,)) on a pygame surface, scaled to its size."""
        import pygame

        width, height = surface.get_size()
        scale = width / (2 * self.constants.x_threshold)
        track_y = int(height * 0.7)
        cart_w, cart_h = 0.2 * scale, 0.12 * scale
        cart_x = width / 2 + state[0] * scale
        surface.fill((255, 255, 255))
        pygame.draw.line(surface, (0, 0, 0), (0, track_y), (width, track_y), 2)
        cart = pygame.Rect(0, 0, cart_w, cart_h)
        cart.center = (int(cart_x), track_y)
        pygame.draw.rect(surface, (40, 40, 40), cart)
        pole_len = 2 * self.constants.half_length * scale
        tip = (cart_x + pole_len * np.sin(state[2]), track_y - pole_len * np.cos(state[2]))
        pygame.draw.line(surface, (202, 152, 101), (cart_x, track_y), tip, max(2, int(0.04 * scale)))
        pygame.draw.circle(surface, (129, 132, 203), (int(cart_x), track_y), max(2, int(0.02 * scale)))


@dataclass(frozen=True)
class CentredCartPole(CartPole):
    """The chapter-4 Cart-Pole (4.4.1): reward 1 - |x|, the negated term of the cost
    C = Σ_t (|x_t| - 1), so the cart must stay centred; it starts centred and upright."""

    name = "cartpole-centred"
    return_label = "return (Σ 1 − |x| per step)"
    #: Chapter 4's COACH row (4.4): β = 0.3, e half the action range; the chapter has no SARSA(λ).
    defaults: ClassVar[LearningDefaults] = LearningDefaults(FEATURES, params={"coach": {"e": (1.0,), "beta": 0.3}})

    def initial_state(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return np.zeros((n, 4))

    def reward(self, state: np.ndarray, action: np.ndarray, next_state: np.ndarray) -> np.ndarray:
        return 1.0 - np.abs(state[:, 0])
