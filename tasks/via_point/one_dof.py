"""The 1-DoF via-point movement (thesis 5.5.2, Figure 5.13): a DMP from 0 to the goal 1 in 0.5 s
that must pass G = 0.25 at 300 ms, the task on which PI² was first compared (Theodorou et al.).

=====  ===================================================  ======
index  observation                                          range
=====  ===================================================  ======
0      the DMP's phase z_t = exp(-α_z t/τ), α_z = -ln 0.01  (0, 1]
=====  ===================================================  ======

The policy is the DMP's forcing term, g(z_t)ᵀw (5.2), linear in a basis of the phase: the default
features are 10 of the DMP's basis functions (dmpbbo's 1-D via-point demo uses 10), so a linear
policy over them is the DMP's weights, and policy search over those weights is the thesis's.

The task integrates the DMP's transformation system (5.1)-(5.2) in Ijspeert et al.'s (2013) form,
τ²ẍ = α(β(g - x) - τẋ) + f, with α = 25, β = α/4 (critically damped, movement_primitives' values),
τ = 0.5 s, from x = 0 at rest toward g = 1: each step of dt = 0.01 s holds the action f for the
step (a zero-order hold) and takes one classical Runge-Kutta step. 50 steps are the 0.5 s.

Reward: minus (5.6), 10⁸ (G - y)² at the step that ends at 300 ms, 0 at every other step, so an
episode's return is minus the thesis's cost.

Keys: UP and DOWN ask for more or less forcing (push the point up or down sooner). COACH's
defaults are chapter 4's rule (4.4), e half the forcing term's range and β = 0.3: chapter 5 gives
none.

Oracle: the forcing term of a reference movement through the via-point: two minimum-jerk segments,
0 → G in 0.3 s and G → 1 in 0.2 s, at rest at both ends and at the via-point; its forcing term is
τ²ẍ - α(β(g - x) - τẋ) along it, a function of the phase alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from tasks.base import FeatureGrid, FeedbackKey, LearningDefaults
from tasks.via_point.costs import (
    DURATION,
    VIA_POINT_1D,
    VIA_TIME,
    via_miss_1d,
    via_step,
)

#: The transformation system's gains (Ijspeert et al. 2013; movement_primitives' defaults).
ALPHA = 25.0
BETA = ALPHA / 4
#: The phase at the movement's end, and the goal.
FINAL_PHASE, GOAL = 0.01, 1.0
#: The bound on the forcing term, in the transformation system's units: about ten times what it
#: takes to hold the point 0.5 away from the spring's path.
MAX_FORCING = 1000.0
BASIS_FUNCTIONS = 10


def phase(t: np.ndarray) -> np.ndarray:
    """z_t = exp(-α_z t/τ), reaching :data:`FINAL_PHASE` at τ."""
    return np.exp(math.log(FINAL_PHASE) * np.asarray(t) / DURATION)


def time_of(z: np.ndarray) -> np.ndarray:
    """The time at which the phase is ``z``."""
    return DURATION * np.log(z) / math.log(FINAL_PHASE)


def acceleration(x: np.ndarray, v: np.ndarray, forcing: np.ndarray, goal: float | np.ndarray = GOAL) -> np.ndarray:
    """ẍ of the transformation system, τ²ẍ = α(β(g - x) - τẋ) + f, for positions, velocities and
    forcing terms of one shape."""
    return (ALPHA * (BETA * (goal - x) - DURATION * v) + forcing) / DURATION**2


def forcing_of(x: np.ndarray, v: np.ndarray, a: np.ndarray, goal: float | np.ndarray = GOAL) -> np.ndarray:
    """The forcing term that makes the transformation system follow a movement: f = τ²ẍ - α(β(g - x) - τẋ)."""
    return DURATION**2 * a - ALPHA * (BETA * (goal - x) - DURATION * v)


def rk4_step(x: np.ndarray, v: np.ndarray, f: np.ndarray, acceleration, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """One classical Runge-Kutta step of dt of ẍ = acceleration(x, ẋ, f), the forcing f held over it."""
    k1x, k1v = v, acceleration(x, v, f)
    k2x, k2v = v + dt / 2 * k1v, acceleration(x + dt / 2 * k1x, v + dt / 2 * k1v, f)
    k3x, k3v = v + dt / 2 * k2v, acceleration(x + dt / 2 * k2x, v + dt / 2 * k2v, f)
    k4x, k4v = v + dt * k3v, acceleration(x + dt * k3x, v + dt * k3v, f)
    return x + dt / 6 * (k1x + 2 * k2x + 2 * k3x + k4x), v + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)


def minimum_jerk(t: np.ndarray, start: float | np.ndarray, end: float | np.ndarray,
                 duration: float) -> tuple[np.ndarray, ...]:
    """Position, velocity and acceleration of a minimum-jerk movement from ``start`` to ``end``."""
    s = np.clip(t / duration, 0.0, 1.0)
    gap = end - start
    return (start + gap * (10 * s**3 - 15 * s**4 + 6 * s**5), gap * (30 * s**2 - 60 * s**3 + 30 * s**4) / duration,
            gap * (60 * s - 180 * s**2 + 120 * s**3) / duration**2)


def reference(t: np.ndarray, via: float | np.ndarray = VIA_POINT_1D,
              goal: float | np.ndarray = GOAL) -> tuple[np.ndarray, ...]:
    """The oracles' movement: minimum-jerk from 0 to ``via`` in 0.3 s, then to ``goal`` in 0.2 s
    (position, velocity, acceleration); ``t`` broadcasts against the via-point and goal."""
    first = minimum_jerk(t, 0.0, via, VIA_TIME)
    second = minimum_jerk(t - VIA_TIME, via, goal, DURATION - VIA_TIME)
    return tuple(np.where(t < VIA_TIME, a, b) for a, b in zip(first, second))


@dataclass(frozen=True)
class Movement:
    """What every via-point movement shares: 0.5 s in steps of 0.01 s, never ended early, no
    teleoperation.

    Attributes
    ----------
    max_steps : int
        Steps per movement: 50 of 0.01 s.
    speed : float
        Live pacing factor.
    """

    max_steps: int = 50
    speed: float = 1.0

    dt = 0.01  # s per step
    operation_keys = ()

    def terminated(self, state: np.ndarray) -> np.ndarray:
        return np.zeros(len(state), dtype=bool)


@dataclass(frozen=True)
class ViaPoint1D(Movement):
    """The 1-DoF via-point movement. See the module docstring."""

    name = "via-point-1dof"
    return_label = "return (−cost (5.6), 10⁸ (G − y₃₀₀ₘₛ)²)"
    state_dim = 3  # position, velocity, steps taken
    obs_dim = 1
    action_dim = 1
    action_names = ("forcing",)
    action_low, action_high = np.array([-MAX_FORCING]), np.array([MAX_FORCING])
    obs_low, obs_high = np.zeros(1), np.ones(1)
    feedback_keys = (
        FeedbackKey("up", 0, +1, "more forcing: push the point up sooner"),
        FeedbackKey("down", 0, -1, "less forcing: hold the point down"),
    )
    discrete_actions = np.array([[-MAX_FORCING], [0.0], [MAX_FORCING]])
    defaults: ClassVar[LearningDefaults] = LearningDefaults(
        FeatureGrid((phase(np.linspace(0.0, DURATION, BASIS_FUNCTIONS)),), kind="dmp"),
        params={"coach": {"e": (MAX_FORCING,), "beta": 0.3}},  # chapter 4's rule (4.4): half the range; β = 0.3
    )

    def initial_state(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """At rest at 0; nothing is drawn."""
        return np.zeros((n, 3))

    def observe(self, state: np.ndarray) -> np.ndarray:
        return phase(state[:, 2:3] * self.dt)

    def step(self, state: np.ndarray, action: np.ndarray) -> np.ndarray:
        """One RK4 step of dt, the forcing term held over it."""
        f = np.clip(np.asarray(action, dtype=float)[:, 0], -MAX_FORCING, MAX_FORCING)
        x, v = rk4_step(state[:, 0], state[:, 1], f, acceleration, self.dt)
        return np.column_stack([x, v, state[:, 2] + 1])

    def reward(self, state: np.ndarray, action: np.ndarray, next_state: np.ndarray) -> np.ndarray:
        """Minus (5.6) at the step that ends at 300 ms, 0 at the others."""
        at_via = next_state[:, 2] == via_step(self.dt)
        return np.where(at_via, -via_miss_1d(next_state[:, 0]), 0.0)

    def oracle(self, obs: np.ndarray) -> np.ndarray:
        """The reference movement's forcing term at each phase (B, 1); shape (B, 1)."""
        x, v, a = reference(time_of(np.clip(obs[:, 0], FINAL_PHASE, 1.0)))
        return forcing_of(x, v, a)[:, None]

    def draw(self, surface: Any, state: np.ndarray) -> None:
        """The point on its vertical track, the via-point and the goal marked."""
        import pygame

        width, height = surface.get_size()
        surface.fill((255, 255, 255))

        def y(value: float) -> int:
            return int(height * (0.9 - 0.8 * value))

        pygame.draw.line(surface, (200, 200, 200), (width // 2, y(0.0)), (width // 2, y(GOAL)), 2)
        pygame.draw.circle(surface, (44, 160, 44), (width // 2, y(VIA_POINT_1D)), 8, 2)
        pygame.draw.line(surface, (90, 90, 90), (width // 2 - 20, y(GOAL)), (width // 2 + 20, y(GOAL)), 2)
        pygame.draw.circle(surface, (214, 39, 40), (width // 2, y(float(state[0]))), 6)
