"""The via-point movement of a planar arm of D joints (thesis 5.5.2, Figures 5.14-5.17), with its
policy in the joint space: one DMP per joint, from the arm straight along x to the semicircle,
whose end effector must pass (0.5, 0.5) at 300 ms.

=====  =====================================================  ======
index  observation                                            range
=====  =====================================================  ======
0      the DMPs' phase z_t = exp(-α_z t/τ), α_z = -ln 0.01    (0, 1]
1..D   the joint angles a_1 … a_D (rad)                       any
=====  =====================================================  ======

The policies' features are of the phase alone (a DMP's basis); the angles are there for what
watches the arm: the teacher, and the mapping of a correction onto the joints.

Action: each joint's forcing term, the DMPs' g(z_t)ᵀw (5.2): a linear policy over the DMP basis
of the phase is the DMPs' weights, D × 10. Each joint's DMP is :mod:`tasks.via_point.one_dof`'s
transformation system (α = 25, β = α/4, τ = 0.5 s, RK4 with the forcing held over each step of
0.01 s), from angle 0 toward its goal angle (:func:`~tasks.via_point.kinematics.goal_angles`).

Reward: minus (5.7) at each step: the joints' squared accelerations at the step's start, the
shoulder's weighed D times the last joint's, and at the step that ends at 300 ms 10⁸ times the
squared distance of the end effector (:mod:`tasks.via_point.kinematics`) from (0.5, 0.5).

Keys: RIGHT/LEFT and UP/DOWN move the end effector along ±x and ±y: the thesis's users corrected
the end effector in the task space (5.5.2), so a correction is one sign per Cartesian axis, and
the learner maps it onto the joints by Algorithm 5.2 (:meth:`ViaPointArm.action_error`):
error_X = h·e·α(z) (5.5), X̃ = FK(q_t) + error_X, q̃ = IK(X̃, q_t), error_q = q̃ - q_t.

**From error_q to the forcing terms (a platform choice).** The thesis's policy gives the joint
angles q_t; ours gives each joint's forcing term, so error_q must become a forcing error. A DMP
of forcing f has its spring's equilibrium at g + f/(αβ) (τ²ä = α(β(g - a) - τȧ) + f is 0 at rest
there), so a forcing change Δf moves the point the joint is pulled to by Δf/(αβ): the forcing
error that pulls each joint by error_q is error_f = αβ·error_q (αβ = 156.25). The joints follow a
moved equilibrium within about 0.1 s (the spring's ω = √(αβ)/τ = 25 rad/s, critically damped).

COACH's defaults here: e = 0.01 per axis, a hundredth of the arm's length (the platform's; the
thesis gives none), β = 0.3 (chapter 4's), and the per-state step, so that e·α is how far a
correction moves the end effector's target at the corrected moment rather than a weight change
whose effect shrinks with the phase (the DMP basis g(z) = z·ψ̄(z) is small late in the movement).
e was chosen after looking: with a first 0.05, COACH alone overshot and the cost swung from
roll-out to roll-out, because a forcing change shows in the position only after the spring's lag
(its mean delay 2/ω = 0.08 s), over which the teacher keeps correcting; of 0.005, 0.01 and 0.02
(COACH alone, one run of 40 roll-outs on 10 DoF in both spaces and on 2 DoF in the joint
space), 0.01 learned steadiest.

Simulated teacher: it watches the end effector (:meth:`ViaPointArm.effector`) and corrects it
toward the reference movement's (:meth:`ViaPointArm.reference_effector`) at the same phase, per
axis: h = sign(X_ref(z) - FK(q)).

Oracle: the forcing terms of a reference movement in the joint space: minimum-jerk from the
straight arm to the pose the inverse kinematics finds for the via-point (started from half the
goal pose) in 0.3 s, then to the goal pose in 0.2 s.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any, ClassVar

import numpy as np

from tasks.base import FeatureGrid, FeedbackKey, LearningDefaults
from tasks.via_point.costs import (
    DURATION,
    VIA_POINT_ARM,
    acceleration_cost,
    via_miss_arm,
    via_step,
)
from tasks.via_point.kinematics import (
    end_effector,
    goal_angles,
    inverse,
    joint_positions,
)
from tasks.via_point.one_dof import (
    ALPHA,
    BASIS_FUNCTIONS,
    BETA,
    FINAL_PHASE,
    MAX_FORCING,
    Movement,
    acceleration,
    forcing_of,
    phase,
    reference,
    rk4_step,
    time_of,
)

#: COACH's error magnitude per Cartesian axis, in the arm's length units (module notes).
CORRECTION = 0.01
#: The keys of the Cartesian corrections, on the channels x (0) and y (1).
CARTESIAN_KEYS = (
    FeedbackKey("right", 0, +1, "move the hand to the right"),
    FeedbackKey("left", 0, -1, "move the hand to the left"),
    FeedbackKey("up", 1, +1, "move the hand up"),
    FeedbackKey("down", 1, -1, "move the hand down"),
)
#: The observation's bound on the joint angles: none (float32's largest, as Gymnasium's boxes take).
UNBOUNDED = float(np.finfo(np.float32).max)


def via_pose(dofs: int) -> np.ndarray:
    """The joint angles that put the end effector on the via-point, near half the goal pose."""
    return inverse(VIA_POINT_ARM, goal_angles(dofs) / 2)


def reference_joints(z: np.ndarray, via: np.ndarray, goal: np.ndarray) -> tuple[np.ndarray, ...]:
    """The reference movement's angles, velocities and accelerations at phases z (B,); each (B, D)."""
    return reference(time_of(np.clip(z, FINAL_PHASE, 1.0))[:, None], via, goal)


@dataclass(frozen=True)
class ViaPointArm(Movement):
    """A planar arm's via-point movement in the joint space. See the module docstring."""

    dofs: ClassVar[int]
    return_label = "return (−cost (5.7))"
    via_point = VIA_POINT_ARM
    feedback_keys = CARTESIAN_KEYS
    feedback_dim = 2
    feedback_names = ("x", "y")
    defaults: ClassVar[LearningDefaults] = LearningDefaults(
        FeatureGrid((phase(np.linspace(0.0, DURATION, BASIS_FUNCTIONS)),), kind="dmp"),
        params={"coach": {"e": (CORRECTION, CORRECTION), "beta": 0.3, "per_state_step": True}},
    )

    @property
    def obs_dim(self) -> int:
        return 1 + self.dofs

    @property
    def obs_low(self) -> np.ndarray:
        return np.concatenate([[0.0], np.full(self.dofs, -UNBOUNDED)])

    @property
    def obs_high(self) -> np.ndarray:
        return np.concatenate([[1.0], np.full(self.dofs, UNBOUNDED)])

    @property
    def state_dim(self) -> int:
        """The angles, their velocities and the steps taken."""
        return 2 * self.dofs + 1

    @property
    def action_dim(self) -> int:
        return self.dofs

    @property
    def action_names(self) -> tuple[str, ...]:
        return tuple(f"joint {d + 1}" for d in range(self.dofs))

    @property
    def action_low(self) -> np.ndarray:
        return np.full(self.dofs, -MAX_FORCING)

    @property
    def action_high(self) -> np.ndarray:
        return np.full(self.dofs, MAX_FORCING)

    @property
    def discrete_actions(self) -> np.ndarray:
        return np.stack([self.action_low, np.zeros(self.dofs), self.action_high])

    @cached_property
    def goal(self) -> np.ndarray:
        return goal_angles(self.dofs)

    def acceleration(self, angles: np.ndarray, velocities: np.ndarray, forcing: np.ndarray) -> np.ndarray:
        """Each joint's DMP: τ²ä = α(β(g - a) - τȧ) + f."""
        return acceleration(angles, velocities, forcing, self.goal)

    def initial_state(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """Straight along x, at rest; nothing is drawn."""
        return np.zeros((n, self.state_dim))

    def joints(self, state: np.ndarray) -> np.ndarray:
        """The joint angles, shape (B, D)."""
        return state[:, : self.dofs]

    def observe(self, state: np.ndarray) -> np.ndarray:
        return np.column_stack([phase(state[:, -1] * self.dt), self.joints(state)])

    def step(self, state: np.ndarray, action: np.ndarray) -> np.ndarray:
        """One RK4 step of dt for every joint, the forcing terms held over it."""
        d = self.dofs
        f = np.clip(np.asarray(action, dtype=float), -MAX_FORCING, MAX_FORCING)
        a, v = rk4_step(state[:, :d], state[:, d:2 * d], f, self.acceleration, self.dt)
        return np.column_stack([a, v, state[:, -1] + 1])

    def reward(self, state: np.ndarray, action: np.ndarray, next_state: np.ndarray) -> np.ndarray:
        """Minus (5.7): the weighted squared accelerations at the step's start, and at the step
        that ends at 300 ms the end effector's miss of the via-point."""
        d = self.dofs
        f = np.clip(np.asarray(action, dtype=float), -MAX_FORCING, MAX_FORCING)
        cost = acceleration_cost(self.acceleration(state[:, :d], state[:, d:2 * d], f))
        at_via = next_state[:, -1] == via_step(self.dt)
        return -(cost + np.where(at_via, via_miss_arm(end_effector(next_state[:, :d])), 0.0))

    @cached_property
    def via_pose(self) -> np.ndarray:
        return via_pose(self.dofs)

    def oracle(self, obs: np.ndarray) -> np.ndarray:
        """The reference movement's forcing terms at each phase; shape (B, D)."""
        return forcing_of(*reference_joints(obs[:, 0], self.via_pose, self.goal), self.goal)

    def effector(self, obs: np.ndarray) -> np.ndarray:
        """The end effector, (B, 2), of the observed angles."""
        return end_effector(obs[:, 1:])

    def reference_effector(self, obs: np.ndarray) -> np.ndarray:
        """The reference movement's end effector at each observed phase; shape (B, 2)."""
        return end_effector(reference_joints(obs[:, 0], self.via_pose, self.goal)[0])

    def action_error(self, obs: np.ndarray, error: np.ndarray) -> np.ndarray:
        """Algorithm 5.2's lines 22-24 and the forcing terms' error (module notes): X̃ = FK(q) +
        error_X, q̃ = IK(X̃, q) started from q, error_f = αβ·(q̃ - q); shape (B, D)."""
        angles = obs[:, 1:]
        return ALPHA * BETA * (inverse(end_effector(angles) + error, angles) - angles)

    def draw(self, surface: Any, state: np.ndarray) -> None:
        """The arm from above, the via-point in green."""
        draw_arm(surface, state[: self.dofs])


def draw_arm(surface: Any, angles: np.ndarray) -> None:
    """A planar arm of ``angles`` (D,) from above, the via-point in green."""
    import pygame

    width, height = surface.get_size()
    surface.fill((255, 255, 255))
    scale = 0.4 * min(width, height)

    def pixel(p: np.ndarray) -> tuple[int, int]:
        return int(width / 2 + scale * p[0]), int(height * 0.8 - scale * p[1])

    points = [pixel(p) for p in joint_positions(angles)]
    pygame.draw.lines(surface, (202, 152, 101), False, points, 3)
    pygame.draw.circle(surface, (44, 160, 44), pixel(VIA_POINT_ARM), 6, 2)


@dataclass(frozen=True)
class ViaPoint2DoF(ViaPointArm):
    dofs: ClassVar[int] = 2
    name = "via-point-2dof"


@dataclass(frozen=True)
class ViaPoint10DoF(ViaPointArm):
    dofs: ClassVar[int] = 10
    name = "via-point-10dof"


@dataclass(frozen=True)
class ViaPoint50DoF(ViaPointArm):
    dofs: ClassVar[int] = 50
    name = "via-point-50dof"
