"""Ball in a cup in pybullet: the KUKA iiwa with the cup fixed to its last link (one URDF), the
ball (a sphere of its own), the string between them, and the world of B runs, one pybullet client
each, driven along cup paths by inverse kinematics.

pybullet is imported when a world is made, so a study that never steps the arm never loads it.
"""

from __future__ import annotations

import re
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Self

import numpy as np

from tasks.ball_in_cup.model import (
    BallInCupConstants,
    catch_reward,
    crosses_rim,
    height_reward,
    offset_at_crossing,
    rim_height,
    string_force,
)

if TYPE_CHECKING:
    from tasks.ball_in_cup.task import BallInCup

#: The arm's seven revolute joints; IK places the last link's frame, the cup's link follows it.
ARM_JOINTS = tuple(range(7))
EFFECTOR_LINK, CUP_LINK = 6, 7
#: The state's columns (:attr:`BallInCupWorld.states`), metres, m/s, radians and seconds.
RIM, AXIS, BALL, BALL_VELOCITY, JOINTS, TIME = (slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12),
                                                slice(12, 19), slice(19, 20))
STATE_DIM = 20
#: Roll, pitch and yaw of the last link with the cup upright: the flange points along +x and the
#: cup's axis, the last link's -x, up.
UPRIGHT = (0.0, np.pi / 2, 0.0)
#: pybullet's IK stops after this many iterations, or once the effector is this near its target (m).
IK_ITERATIONS, IK_RESIDUAL = 20, 1e-6


def _cup(c: BallInCupConstants) -> str:
    """The cup's link: its frame at the centre of the bottom's outer face (where the string is
    tied), z along its axis, a disc for the bottom and flat boxes around it for the wall, their
    inner faces at the inner radius."""
    r, t, h, n = c.cup_inner_radius, c.cup_wall, c.cup_height, c.cup_wall_boxes
    width = 2 * (r + t) * float(np.tan(np.pi / n))  # the boxes meet at the wall's outer face
    shapes = [(f'<origin xyz="0 0 {t / 2!r}"/>', f'<cylinder radius="{r + t!r}" length="{t!r}"/>')]
    for k in range(n):
        angle = 2 * np.pi * k / n
        x, y = (r + t / 2) * float(np.cos(angle)), (r + t / 2) * float(np.sin(angle))
        shapes.append((f'<origin xyz="{x!r} {y!r} {h / 2!r}" rpy="0 0 {angle!r}"/>',
                       f'<box size="{t!r} {width!r} {h!r}"/>'))
    geometry = "".join(f"<collision>{o}<geometry>{g}</geometry></collision><visual>{o}<geometry>{g}</geometry></visual>"
                       for o, g in shapes)
    # A thin-walled tube's moments, for the cup's mass; it is fixed to the position-controlled arm.
    inertia = c.cup_mass * (r**2 / 2 + h**2 / 12)
    return (f'<link name="cup"><inertial><origin xyz="0 0 {h / 2!r}"/><mass value="{c.cup_mass!r}"/>'
            f'<inertia ixx="{inertia!r}" ixy="0" ixz="0" iyy="{inertia!r}" iyz="0" izz="{inertia!r}"/></inertial>'
            f"{geometry}</link>")


def urdf(c: BallInCupConstants, kuka: Path) -> str:
    """pybullet's KUKA iiwa (``kuka``, its ``model.urdf``) with the cup fixed to its last link,
    ``mount`` along the flange's axis, the cup's axis across it.

    The arm's collision shapes are dropped, so that only the ball and the cup touch; its mesh
    paths are made absolute, for the document is written elsewhere.
    """
    arm = kuka.read_text()
    arm = re.sub(r"<collision>.*?</collision>", "", arm, flags=re.S)
    arm = arm.replace('filename="meshes/', f'filename="{kuka.parent / "meshes"}/')
    mount = (f'<joint name="stick" type="fixed"><parent link="lbr_iiwa_link_7"/><child link="cup"/>'
             f'<origin xyz="0 0 {c.mount!r}" rpy="0 {-np.pi / 2!r} 0"/></joint>')
    return arm.replace("</robot>", _cup(c) + mount + "\n</robot>")


def limited_step(commanded: np.ndarray, solutions: np.ndarray, reach: float) -> np.ndarray:
    """The joint angles ``solutions`` (B, 7), or the point on the line to them from ``commanded``
    (B, 7) where the joint that moves most has moved ``reach`` (rad): all joints are slowed alike,
    so the arm keeps to the solution's direction in joint space."""
    step = solutions - commanded
    largest = np.abs(step).max(axis=1, keepdims=True)
    return commanded + step * reach / np.maximum(largest, reach)


class BallInCupWorld:
    """B runs of ball in a cup, one pybullet client (``DIRECT``) each, stepped together.

    Implements :class:`tasks.world.World`. A run's action is the target of the cup's rim centre
    for the next control step, as an offset from :attr:`home`; the cup is held upright.

    Parameters
    ----------
    task : BallInCup
        Its constants, and ``max_steps``: the roll-out's last control step adds (5.9) when it
        applies, and ends the run.
    n_runs : int

    Attributes
    ----------
    task : BallInCup
    constants : BallInCupConstants
        The task's.
    clients : tuple of int
        Each run's pybullet client; ``solver`` is one more, holding a bare arm for the inverse kinematics.
    arms, balls : tuple of int
        Each run's arm with its cup, and its ball, in its client.
    home : array, shape (3,)
        The rim's centre at the rest pose, where every run starts (m).
    commanded : array, shape (B, 7)
        The joint angles each run's motors were last sent to (rad).
    rows : array, shape (B, 20)
        Each run's state as read from the engine after its start or its last control step.
    step_index : array of int, shape (B,)
        Control steps taken in each run's roll-out.
    peak : array, shape (B,)
        The ball's greatest height above the rim so far in each roll-out (m).
    crossed : array of bool, shape (B,)
        Whether each run's ball has passed the rim's plane going down (t_c is past).
    actions : list of lists of arrays, shape (3,)
        Each run's actions since its start, what :meth:`save` keeps.
    """

    def __init__(self, task: BallInCup, n_runs: int):
        import pybullet as p
        import pybullet_data

        self._p = p
        self.task = task
        self.constants = constants = task.constants
        kuka = Path(pybullet_data.getDataPath()) / "kuka_iiwa" / "model.urdf"
        self.clients = tuple(p.connect(p.DIRECT) for _ in range(n_runs))
        with tempfile.TemporaryDirectory(prefix="ball-in-cup-") as folder:
            path = Path(folder) / "ball_in_cup.urdf"
            path.write_text(urdf(constants, kuka))
            self.arms = tuple(self._load_arm(str(path), client) for client in self.clients)
        self.balls = tuple(self._load_ball(client) for client in self.clients)
        self.solver = p.connect(p.DIRECT)
        self._solver_arm = p.loadURDF(str(kuka), useFixedBase=True, physicsClientId=self.solver)
        limits = [p.getJointInfo(self._solver_arm, j, physicsClientId=self.solver)[8:10] for j in ARM_JOINTS]
        self._lower, self._upper = (np.array(side) for side in zip(*limits))
        self._upright = p.getQuaternionFromEuler(UPRIGHT)
        self.commanded = np.tile(np.asarray(constants.rest_pose), (n_runs, 1))
        self.step_index = np.zeros(n_runs, dtype=int)
        self.peak = np.zeros(n_runs)
        self.crossed = np.zeros(n_runs, dtype=bool)
        self.actions: list[list[np.ndarray]] = [[] for _ in range(n_runs)]
        self.rows = np.zeros((n_runs, STATE_DIM))
        for run in range(n_runs):
            self._start(run)
        self.home = self.states[0, RIM].copy()
        # The effector's target is the rim's less this offset, fixed while the cup is upright.
        self._rim_from_effector = self.home - self._effector(0)

    def _load_arm(self, path: str, client: int) -> int:
        p, c = self._p, self.constants
        p.setGravity(0.0, 0.0, -c.gravity, physicsClientId=client)
        p.setTimeStep(c.substep, physicsClientId=client)
        # The arm's links have no collision shapes left, from which pybullet would compute their inertia.
        arm = p.loadURDF(path, useFixedBase=True, flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=client)
        # Bullet's default drag on every link (0.04, linear and quadratic) is no part of the toy.
        p.changeDynamics(arm, -1, linearDamping=0.0, angularDamping=0.0, physicsClientId=client)
        return arm

    def _load_ball(self, client: int) -> int:
        p, c = self._p, self.constants
        # pybullet gives a sphere of uniform density its moment, 2/5 m r².
        ball = p.createMultiBody(c.ball_mass, p.createCollisionShape(p.GEOM_SPHERE, radius=c.ball_radius,
                                                                     physicsClientId=client),
                                 p.createVisualShape(p.GEOM_SPHERE, radius=c.ball_radius, physicsClientId=client),
                                 physicsClientId=client)
        # No drag either: the air's on the ball is about 1 % of its weight at 3 m/s.
        p.changeDynamics(ball, -1, linearDamping=0.0, angularDamping=0.0, physicsClientId=client)
        return ball

    def _start(self, run: int) -> None:
        """The run at the rest pose, the ball hanging still at the string's length below the cup."""
        p, client, arm = self._p, self.clients[run], self.arms[run]
        rest = self.constants.rest_pose
        for joint in ARM_JOINTS:
            p.resetJointState(arm, joint, rest[joint], 0.0, physicsClientId=client)
        anchor = self._anchors([run])[0][0]
        below = anchor - np.array([0.0, 0.0, self.constants.string_length])
        p.resetBasePositionAndOrientation(self.balls[run], below.tolist(), [0, 0, 0, 1], physicsClientId=client)
        p.resetBaseVelocity(self.balls[run], [0, 0, 0], [0, 0, 0], physicsClientId=client)
        self.commanded[run] = rest
        self.step_index[run] = 0
        self.crossed[run] = False
        self.actions[run] = []
        self.rows[run] = row = self._read(run)
        self.peak[run] = rim_height(row[BALL], row[RIM])

    def _effector(self, run: int) -> np.ndarray:
        state = self._p.getLinkState(self.arms[run], EFFECTOR_LINK, computeForwardKinematics=True,
                                     physicsClientId=self.clients[run])
        return np.array(state[4])  # the link's URDF frame, which IK places

    def _anchors(self, runs: list[int]) -> tuple[np.ndarray, np.ndarray]:
        """Where the runs' strings are tied, the cup's frame, and how fast it moves: (len(runs), 3) each."""
        com, _, _, _, frame, _, velocity, spin = (np.array(column) for column in zip(*(
            self._p.getLinkState(self.arms[run], CUP_LINK, computeLinkVelocity=True, computeForwardKinematics=True,
                                 physicsClientId=self.clients[run]) for run in runs)))
        arm = frame - com  # pybullet gives the velocity of the centre of mass; the frame turns about it
        # ω × r written out: np.cross's axis handling takes longer than the products, every engine step.
        return frame, velocity + spin[:, [1, 2, 0]] * arm[:, [2, 0, 1]] - spin[:, [2, 0, 1]] * arm[:, [1, 2, 0]]

    def _rows(self, runs: list[int]) -> np.ndarray:
        """Some runs' state rows, shape (len(runs), STATE_DIM)."""
        return np.array([self._read(run) for run in runs]).reshape(-1, STATE_DIM)

    def _read(self, run: int) -> np.ndarray:
        """One run's state row, shape (STATE_DIM,)."""
        p, client = self._p, self.clients[run]
        cup = p.getLinkState(self.arms[run], CUP_LINK, computeForwardKinematics=True, physicsClientId=client)
        axis = np.array(p.getMatrixFromQuaternion(cup[5])).reshape(3, 3)[:, 2]
        rim = np.array(cup[4]) + self.constants.cup_height * axis
        ball, _ = p.getBasePositionAndOrientation(self.balls[run], physicsClientId=client)
        ball_velocity, _ = p.getBaseVelocity(self.balls[run], physicsClientId=client)
        angles = [state[0] for state in p.getJointStates(self.arms[run], ARM_JOINTS, physicsClientId=client)]
        time = self.step_index[run] * self.constants.control_period
        return np.concatenate((rim, axis, ball, ball_velocity, angles, [time]))

    @property
    def states(self) -> np.ndarray:
        """Every run's state, shape (B, 20): the rim's centre, the cup's axis (a unit vector out
        through the rim), the ball's centre and velocity, the arm's joint angles and the time
        into the roll-out (columns :data:`RIM`, :data:`AXIS`, :data:`BALL`, :data:`BALL_VELOCITY`,
        :data:`JOINTS`, :data:`TIME`). They are read from the engine once, after each start and
        control step (:attr:`rows`), however often they are asked for."""
        return self.rows.copy()

    def reset(self, run: int, rng: np.random.Generator, scenario: int | None = None) -> None:
        """Start the run's roll-out at rest (:meth:`_start`); nothing is drawn, the start is fixed."""
        if scenario is not None:
            raise ValueError(f"ball in a cup has no evaluation scenarios (asked for scenario {scenario})")
        self._start(run)

    def observe(self) -> np.ndarray:
        """Each run's phase, the step over the last step in [0, 1], and its rim's offset from
        :attr:`home`; shape (B, 4)."""
        last = self.task.max_steps - 1
        return np.column_stack([np.minimum(self.step_index, last) / last, self.rows[:, RIM] - self.home])

    def solve(self, rim_target: np.ndarray, angles: np.ndarray) -> np.ndarray:
        """The joint angles (rad, shape (7,)) that put the rim's centre at ``rim_target`` with the
        cup upright, by pybullet's damped-least-squares IK started from the arm's ``angles`` (7,):
        first pulled in its null space towards the rest pose, within the joints' limits, then
        refined without that pull, whose bias leaves the effector millimetres off its target."""
        p, c, arm = self._p, self.constants, self._solver_arm
        effector = (np.asarray(rim_target) - self._rim_from_effector).tolist()
        for joint in ARM_JOINTS:
            p.resetJointState(arm, joint, float(angles[joint]), physicsClientId=self.solver)
        nearby = p.calculateInverseKinematics(
            arm, EFFECTOR_LINK, effector, self._upright, lowerLimits=self._lower.tolist(),
            upperLimits=self._upper.tolist(), jointRanges=(self._upper - self._lower).tolist(),
            restPoses=list(c.rest_pose), maxNumIterations=IK_ITERATIONS, residualThreshold=IK_RESIDUAL,
            physicsClientId=self.solver)
        for joint in ARM_JOINTS:
            p.resetJointState(arm, joint, nearby[joint], physicsClientId=self.solver)
        exact = p.calculateInverseKinematics(arm, EFFECTOR_LINK, effector, self._upright,
                                             maxNumIterations=IK_ITERATIONS, residualThreshold=IK_RESIDUAL,
                                             physicsClientId=self.solver)
        return np.clip(exact, self._lower, self._upper)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Drive every cup towards its rim target, :attr:`home` plus the action (B, 3), clipped
        to the task's bounds, for one control step; returns (reward (B,), terminal (B,)).

        Each run's target becomes joint angles (:meth:`solve`), approached no faster than the
        joints' velocity limit allows (:func:`limited_step`); the motors then follow the straight
        line in joint space from the last command to the new one, one point per engine step, with
        its velocity as feed-forward. Before each engine step the string pulls the ball and, back,
        the cup (:func:`~tasks.ball_in_cup.model.string_force`). The reward is (5.8) in the step
        where the ball first passes the rim's plane going down, and (5.9) in the roll-out's last
        step if the ball never rose above the rim; their sum over a roll-out is
        :func:`~tasks.ball_in_cup.model.episode_reward`.
        """
        offsets = np.clip(np.asarray(action, dtype=float).reshape(len(self.arms), 3), self.task.action_low,
                          self.task.action_high)
        return self._advance(list(range(len(self.arms))), self.home + offsets)

    def _advance(self, runs: list[int], action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`step` for some of the runs, their actions of shape (len(runs), 3)."""
        p, c = self._p, self.constants
        before = self.rows[runs]
        solutions = np.array([self.solve(target, row[JOINTS]) for target, row in zip(action, before)])
        commanded = self.commanded[runs]
        targets = limited_step(commanded, solutions, c.max_joint_velocity * c.control_period)
        velocity = ((targets - commanded) / c.control_period).tolist()
        forces, gains = [c.motor_force] * len(ARM_JOINTS), [c.position_gain] * len(ARM_JOINTS)
        for k in range(1, c.substeps + 1):
            share = k / c.substeps
            self._pull_strings(runs)
            for i, run in enumerate(runs):
                client = self.clients[run]
                p.setJointMotorControlArray(self.arms[run], ARM_JOINTS, p.POSITION_CONTROL,
                                            targetPositions=((1 - share) * commanded[i] + share * targets[i]).tolist(),
                                            targetVelocities=velocity[i], forces=forces, positionGains=gains,
                                            physicsClientId=client)
                p.stepSimulation(physicsClientId=client)
        self.commanded[runs] = targets
        self.step_index[runs] += 1
        for run, target in zip(runs, action):
            self.actions[run].append(target.copy())
        self.rows[runs] = after = self._rows(runs)
        return self._reward(runs, before, after), self.step_index[runs] >= self.task.max_steps

    def _pull_strings(self, runs: list[int]) -> None:
        """Apply each run's string force to its ball and its reaction to the cup, for one engine
        step (Bullet clears applied forces after every step)."""
        p = self._p
        anchors, anchor_velocities = self._anchors(runs)
        balls = [p.getBasePositionAndOrientation(self.balls[run], physicsClientId=self.clients[run])[0] for run in runs]
        ball_velocities = [p.getBaseVelocity(self.balls[run], physicsClientId=self.clients[run])[0] for run in runs]
        forces = string_force(np.array(balls), np.array(ball_velocities), anchors, anchor_velocities, self.constants)
        for i, run in enumerate(runs):
            client = self.clients[run]
            p.applyExternalForce(self.balls[run], -1, forces[i].tolist(), balls[i], p.WORLD_FRAME,
                                 physicsClientId=client)
            p.applyExternalForce(self.arms[run], CUP_LINK, (-forces[i]).tolist(), anchors[i].tolist(), p.WORLD_FRAME,
                                 physicsClientId=client)

    def _reward(self, runs: list[int], before: np.ndarray, after: np.ndarray) -> np.ndarray:
        """This step's share of the runs' roll-out rewards; updates their ``peak`` and ``crossed``."""
        c = self.constants
        height = rim_height(after[:, BALL], after[:, RIM])
        first = crosses_rim(rim_height(before[:, BALL], before[:, RIM]), height) & ~self.crossed[runs]
        offset = offset_at_crossing(before[:, BALL], before[:, RIM], after[:, BALL], after[:, RIM])
        reward = np.where(first, catch_reward(offset, c.alpha), 0.0)
        self.crossed[runs] |= first
        self.peak[runs] = np.maximum(self.peak[runs], height)
        ends = self.step_index[runs] == self.task.max_steps
        return reward + np.where(ends & (self.peak[runs] <= 0), height_reward(self.peak[runs], c), 0.0)

    def save(self, run: int) -> dict[str, np.ndarray]:
        """The run's whole state: the actions of its roll-out so far, shape (steps, 3), from
        which :meth:`restore` replays it from the fixed start.

        pybullet's own snapshots (``saveState``, ``saveBullet``) give back every body's position
        and velocity but not the contact points Bullet carries from one step to the next: runs
        restored with their ball rolling in the cup drifted from their original paths by up to
        1.5 mm. A replay from the start, where the ball hangs far from the cup and no contact is
        carried, is exact.
        """
        return {"actions": np.array(self.actions[run]).reshape(-1, 3)}

    def restore(self, run: int, saved: dict[str, np.ndarray]) -> None:
        """Put the run where :meth:`save` found it: its start, then the saved actions, this run alone."""
        self._start(run)
        for action in saved["actions"]:
            self._advance([run], action[None])

    def close(self) -> None:
        """Disconnect this world's pybullet clients; closing twice does nothing more."""
        for client in (*self.clients, self.solver):
            if client is not None and self._p.getConnectionInfo(physicsClientId=client)["isConnected"]:
                self._p.disconnect(physicsClientId=client)
        self.clients, self.solver = (), None

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
