"""The via-point movement of a planar arm of D joints with its policy in the Cartesian space
(thesis 5.3.1, Algorithm 5.1; 5.5.2, Figures 5.15-5.17): one DMP per axis of the end effector,
from the straight arm's tip (1, 0) to the tip of the semicircle, (0, 1/(D sin(π/2D))), the joints
following by inverse kinematics; the end effector must pass (0.5, 0.5) at 300 ms.

=====  =====================================================  ======
index  observation                                            range
=====  =====================================================  ======
0      the DMPs' phase z_t = exp(-α_z t/τ), α_z = -ln 0.01    (0, 1]
1, 2   the arm's end effector x, y (FK of its joints)         [-1, 1]
=====  =====================================================  ======

Action: the forcing terms of the x and y DMPs, g(z_t)ᵀw (5.2), 2 × 10 weights: the transformation
system of :mod:`tasks.via_point.one_dof` (α = 25, β = α/4, τ = 0.5 s, RK4, the forcing held over
each step of 0.01 s) moves the requested point X_t; then the joints are q_{t+1} = IK(X_{t+1}, q_t)
(Algorithm 5.1, line 10), the damped least squares of :func:`~tasks.via_point.kinematics.inverse`
started from the present joints, so it finds the solution near them, as 5.3.1 asks. A request out
of reach gives the nearest reachable pose.

**Why analytic kinematics.** Issue 12 allows them, and the experiment needs nothing else: the
arm's joints are set, not driven (no contact, no dynamics), and closed-form forward kinematics and
Jacobians step the IK of a batch of arms at once, where a 50-link pybullet body would be solved arm
by arm (:mod:`tasks.via_point.kinematics`).

Reward: minus (5.7) at each step. The joints' accelerations are the central finite differences
of the IK's joints, ä_t = (q_{t+1} - 2q_t + q_{t-1})/dt² (at the first step q_{-1} = q_0, the
arm at rest), the shoulder's weighed D times the last joint's; at the step that ends at 300 ms,
10⁸ times the squared distance of the arm's end effector (FK of its joints) from (0.5, 0.5).

Keys: RIGHT/LEFT and UP/DOWN ask for more or less forcing of x and of y: plain COACH on the
policy's own dimensions. COACH's defaults: e = αβ·0.01 = 1.5625 per axis, the forcing change that
moves a DMP's equilibrium by 0.01 (:mod:`tasks.via_point.arm`'s e in the joint space, chosen as
it says, so a correction moves the end effector's target alike in both spaces), β = 0.3, the
per-state step.

Simulated teacher: as in the joint space, it watches the end effector and corrects it toward the
reference movement's at the same phase, per axis.

Oracle: the forcing terms that make the DMPs follow the reference movement's end effector (the
joint space's reference, minimum-jerk through the IK via pose, mapped by FK with its velocity and
acceleration, :func:`~tasks.via_point.kinematics.effector_motion`).

State: X (2), Ẋ (2), the joints q_t (D) and q_{t-1} (D), the steps taken.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any, ClassVar

import numpy as np

from tasks.base import FeatureGrid, LearningDefaults
from tasks.via_point.arm import (
    CARTESIAN_KEYS,
    CORRECTION,
    draw_arm,
    reference_joints,
    via_pose,
)
from tasks.via_point.costs import (
    DURATION,
    VIA_POINT_ARM,
    acceleration_cost,
    via_miss_arm,
    via_step,
)
from tasks.via_point.kinematics import (
    REACH,
    effector_motion,
    end_effector,
    goal_angles,
    inverse,
)
from tasks.via_point.one_dof import (
    ALPHA,
    BASIS_FUNCTIONS,
    BETA,
    MAX_FORCING,
    Movement,
    acceleration,
    forcing_of,
    phase,
    rk4_step,
)


@dataclass(frozen=True)
class ViaPointCartesian(Movement):
    """A planar arm's via-point movement in the Cartesian space. See the module docstring."""

    dofs: ClassVar[int]
    return_label = "return (−cost (5.7))"
    via_point = VIA_POINT_ARM
    obs_dim = 3
    #: the end effector within the reach, and the rounding of a sum of D links of 1/D
    obs_low, obs_high = np.array([0.0, -REACH - 1e-9, -REACH - 1e-9]), np.array([1.0, REACH + 1e-9, REACH + 1e-9])
    action_dim = 2
    action_names = ("x forcing", "y forcing")
    action_low, action_high = np.full(2, -MAX_FORCING), np.full(2, MAX_FORCING)
    discrete_actions = np.array([[-MAX_FORCING] * 2, [0.0, 0.0], [MAX_FORCING] * 2])
    feedback_keys = CARTESIAN_KEYS
    defaults: ClassVar[LearningDefaults] = LearningDefaults(
        FeatureGrid((phase(np.linspace(0.0, DURATION, BASIS_FUNCTIONS)),), kind="dmp"),
        params={"coach": {"e": (ALPHA * BETA * CORRECTION,) * 2, "beta": 0.3, "per_state_step": True}},
    )

    @property
    def state_dim(self) -> int:
        return 5 + 2 * self.dofs

    @cached_property
    def start(self) -> np.ndarray:
        """The straight arm's tip, (1, 0)."""
        return end_effector(np.zeros(self.dofs))

    @cached_property
    def goal(self) -> np.ndarray:
        """The semicircle's tip, on the y axis."""
        return end_effector(goal_angles(self.dofs))

    @cached_property
    def via_pose(self) -> np.ndarray:
        return via_pose(self.dofs)

    def acceleration(self, position: np.ndarray, velocity: np.ndarray, forcing: np.ndarray) -> np.ndarray:
        """Each axis's DMP: τ²Ẍ = α(β(g - X) - τẊ) + f."""
        return acceleration(position, velocity, forcing, self.goal)

    def initial_state(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """The arm straight along x, at rest; nothing is drawn."""
        state = np.zeros((n, self.state_dim))
        state[:, :2] = self.start
        return state

    def joints(self, state: np.ndarray) -> np.ndarray:
        """q_t, shape (B, D)."""
        return state[:, 4 : 4 + self.dofs]

    def observe(self, state: np.ndarray) -> np.ndarray:
        return np.column_stack([phase(state[:, -1] * self.dt), end_effector(self.joints(state))])

    def step(self, state: np.ndarray, action: np.ndarray) -> np.ndarray:
        """One RK4 step of dt of the point, the forcing held over it; then the joints by IK from q_t."""
        f = np.clip(np.asarray(action, dtype=float), -MAX_FORCING, MAX_FORCING)
        x, v = rk4_step(state[:, :2], state[:, 2:4], f, self.acceleration, self.dt)
        q = self.joints(state)
        return np.column_stack([x, v, inverse(x, q), q, state[:, -1] + 1])

    def reward(self, state: np.ndarray, action: np.ndarray, next_state: np.ndarray) -> np.ndarray:
        """Minus (5.7): the joints' accelerations by central differences, and at the step that
        ends at 300 ms the end effector's miss of the via-point."""
        d = self.dofs
        before, now, after = state[:, 4 + d : 4 + 2 * d], self.joints(state), self.joints(next_state)
        cost = acceleration_cost((after - 2 * now + before) / self.dt**2)
        at_via = next_state[:, -1] == via_step(self.dt)
        return -(cost + np.where(at_via, via_miss_arm(end_effector(after)), 0.0))

    def oracle(self, obs: np.ndarray) -> np.ndarray:
        """The forcing terms of the reference movement's end effector at each phase; shape (B, 2)."""
        x, v, a = effector_motion(*reference_joints(obs[:, 0], self.via_pose, goal_angles(self.dofs)))
        return forcing_of(x, v, a, self.goal)

    def effector(self, obs: np.ndarray) -> np.ndarray:
        """The arm's end effector, (B, 2), as observed."""
        return obs[:, 1:3]

    def reference_effector(self, obs: np.ndarray) -> np.ndarray:
        """The reference movement's end effector at each observed phase; shape (B, 2)."""
        return end_effector(reference_joints(obs[:, 0], self.via_pose, goal_angles(self.dofs))[0])

    def draw(self, surface: Any, state: np.ndarray) -> None:
        """The arm from above, the via-point in green."""
        draw_arm(surface, state[4 : 4 + self.dofs])


@dataclass(frozen=True)
class ViaPoint2DoFCartesian(ViaPointCartesian):
    dofs: ClassVar[int] = 2
    name = "via-point-2dof-cartesian"


@dataclass(frozen=True)
class ViaPoint10DoFCartesian(ViaPointCartesian):
    dofs: ClassVar[int] = 10
    name = "via-point-10dof-cartesian"


@dataclass(frozen=True)
class ViaPoint50DoFCartesian(ViaPointCartesian):
    dofs: ClassVar[int] = 50
    name = "via-point-50dof-cartesian"
