"""The planar arms of the via-point experiments (thesis 5.5.2, Figures 5.14-5.17), analytically.

D revolute joints in a plane, D links of length 1/D (the arm is 1 long whatever D), the base at
the origin, each joint angle a_d relative to the link before it, so the d-th link points at
φ_d = a_1 + … + a_d. These are the arms of dmpbbo's ``demos/python/bbo_of_dmps/arm2D`` (Stulp),
which reproduces the experiment the thesis replicates [101]:

- **start**: every angle 0, the arm straight along x (5.5.2);
- **goal**: every angle π/D but the first, π/2D: the links then point at the odd multiples of
  π/2D, a half polygon whose end effector lies on the y axis (the "semicircle" of Figure 5.14;
  dmpbbo's ``angles_goal``).

**Why analytic, not pybullet.** The experiment needs the end effector's path and the joints'
accelerations, no contact and no dynamics (the policies set the angles); closed-form kinematics
give both exactly for a batch of arms at once, where a 50-link pybullet body would be stepped
arm by arm. The arms of the writing and ball-in-a-cup experiments, which touch or throw
something, are pybullet's.

**Inverse kinematics** (Algorithm 5.2, line 23: IK(X̃_t, q_t)) is iterative and starts from the
current angles, as 5.3.1 asks, so its answer is the solution near them: damped least squares,
Δa = Jᵀ(JJᵀ + μ²I)⁻¹(X̃ - FK(a)) (Wampler 1986; Buss 2004, "Introduction to inverse kinematics
with Jacobian transpose, pseudoinverse and damped least squares methods"), μ = 0.01, at most 50
iterations or until the error is below 10⁻⁶. A target beyond the arm's reach (farther than 1
from the base) is first brought to the nearest point within it, along its direction: iterated
toward the unreachable point itself, the least squares swing a nearly straight arm about
(measured: the tip thrown to the far side of the base within a step).
"""

from __future__ import annotations

import numpy as np

#: μ of the damped least squares, in the arm's length units.
DAMPING = 0.01
#: Iterations of the inverse kinematics, and the end effector's error at which it stops.
IK_ITERATIONS, IK_TOLERANCE = 50, 1e-6
#: How far the end effector reaches from the base: the arm's length.
REACH = 1.0


def goal_angles(dofs: int) -> np.ndarray:
    """The semicircle of Figure 5.14: π/D per joint, π/2D at the shoulder."""
    angles = np.full(dofs, np.pi / dofs)
    angles[0] /= 2
    return angles


def joint_positions(angles: np.ndarray) -> np.ndarray:
    """The base, every joint and the end effector, shape (..., D + 1, 2), for angles (..., D)."""
    headings = np.cumsum(angles, axis=-1)
    links = np.stack([np.cos(headings), np.sin(headings)], axis=-1) / angles.shape[-1]
    zero = np.zeros(links.shape[:-2] + (1, 2))
    return np.concatenate([zero, np.cumsum(links, axis=-2)], axis=-2)


def end_effector(angles: np.ndarray) -> np.ndarray:
    """The end effector, shape (..., 2)."""
    return joint_positions(angles)[..., -1, :]


def jacobian(angles: np.ndarray) -> np.ndarray:
    """∂(end effector)/∂(angles), shape (..., 2, D): joint d turns everything beyond it."""
    positions = joint_positions(angles)
    beyond = positions[..., -1:, :] - positions[..., :-1, :]  # from each joint to the end effector
    return np.stack([-beyond[..., 1], beyond[..., 0]], axis=-2)


def inverse(target: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Angles near ``angles`` (..., D) that put the end effector at ``target`` (..., 2), by damped
    least squares (module notes); a target out of reach gives the nearest reachable pose."""
    angles = np.array(angles, dtype=float)
    distance = np.linalg.norm(target, axis=-1, keepdims=True)
    target = target * np.minimum(1.0, REACH / np.maximum(distance, np.finfo(float).tiny))
    for _ in range(IK_ITERATIONS):
        error = target - end_effector(angles)
        moving = np.linalg.norm(error, axis=-1, keepdims=True) >= IK_TOLERANCE  # an arm there stops, as alone
        if not moving.any():
            break
        j = jacobian(angles)
        jjt = j @ np.swapaxes(j, -1, -2) + DAMPING ** 2 * np.eye(2)
        angles += np.where(moving, (np.swapaxes(j, -1, -2) @ np.linalg.solve(jjt, error[..., None]))[..., 0], 0.0)
    return angles


def effector_motion(angles: np.ndarray, velocities: np.ndarray,
                    accelerations: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The end effector's position, velocity and acceleration, each (..., 2), for the joints'
    (..., D): the k-th link, 1/D long at φ_k = a_1 + … + a_k, adds (-sin φ_k, cos φ_k) φ̇_k / D to
    the velocity and ((-sin φ_k, cos φ_k) φ̈_k - (cos φ_k, sin φ_k) φ̇_k²) / D to the acceleration."""
    headings, turning, turning_faster = (np.cumsum(x, axis=-1) for x in (angles, velocities, accelerations))
    along = np.stack([np.cos(headings), np.sin(headings)], axis=-1) / angles.shape[-1]
    across = np.stack([-along[..., 1], along[..., 0]], axis=-1)
    velocity = (across * turning[..., None]).sum(axis=-2)
    acceleration = (across * turning_faster[..., None] - along * turning[..., None] ** 2).sum(axis=-2)
    return along.sum(axis=-2), velocity, acceleration
