"""Ball in a cup with a 7-DoF arm (thesis 5.5.3, Figures 5.18-5.21): the world and its cost.

"The game uses a toy composed of a ball attached to a cup with a string. The cup is held with
the hand of the player, or attached to the end effector of the robot in this case. Initially, the
ball is hanging steady below the cup, and the arm has to move the cup fast enough to launch the
ball high in the air to catch it during the landing." The thesis's policy "computes the
trajectory of the end-effector" (a ProMP of it, (5.3)), turned into joints by inverse
kinematics; so here a run's action is where the cup goes next.

=====  ==========================================  ======
index  state (:attr:`BallInCupWorld.states`)       unit
=====  ==========================================  ======
0-2    the rim's centre (x_c, y_c, z_c)            m
3-5    the cup's axis, out through the rim         1
6-8    the ball's centre (x_b, y_b, z_b)           m
9-11   the ball's velocity                         m/s
12-18  the arm's joint angles, joints 1-7          rad
19     time into the roll-out                      s
=====  ==========================================  ======

Positions are in the arm's base frame: x forward, y to the left, z up.

=====  =====================================  ======
index  observation                            range
=====  =====================================  ======
0      phase of the roll-out: step / (T - 1)  [0, 1]
1-3    the rim's offset from its rest (x,y,z) m
=====  =====================================  ======

The policy is a ProMP of the cup's path, x_t = g(z_t)ᵀw (5.3): the default feature map is a
ProMP basis of 40 normalised Gaussians of the phase (the first observation), so COACH's features
are the basis functions of the phase and its update is Algorithm 5.1's, per Cartesian axis; PI²
searches the same weights. The rim's offset is observed for the teacher, who watches the cup.

Action: where the rim's centre goes in the next control step, as an offset from its rest position
:attr:`BallInCupWorld.home` (about (0.70, 0, 0.78) m), (x, y, z) in m, shape (B, 3), within
±0.3 m per axis (:data:`REACH`); the cup is held upright. A policy of zeros holds the arm still:
the thesis's "policy that does not request any movement", where learning from scratch starts.

Reward (:func:`~tasks.ball_in_cup.model.episode_reward`, per step in :meth:`BallInCupWorld.step`):
(5.8), exp(-α(x_c - x_b)² - α(y_c - y_b)²) with α = 100 m⁻² (Kober and Peters', from memory), at
t_c, the first time the ball passes the rim's plane going down, wherever it passes it; else
(5.9), (z_b - z_c)/(l_s + l_c) at the ball's highest point relative to the rim, if it never
rose above the rim's plane (z_b ≤ z_c throughout); else 0. l_s = 0.30 m is the string, from
where it is tied, the centre of the cup's bottom, outside, to the ball's centre; l_c = 0.10 m the
cup, from its bottom's outer face to its rim: l_s + l_c is how far the ball hangs below the rim
at rest ("the distance between the ball and the rim of the cup when the ball is hanging
motionless"), so (5.9) is -1 for a ball that never moved. The cost Figures 5.19-5.21 plot is
minus the reward ("the reward function is transformed into a cost function multiplying it by
-1"), :func:`~tasks.ball_in_cup.model.cost`: from -1 (through the rim's centre) to 1 (never
moved), every roll-out whose ball came down through the rim's plane below every one whose
ball never rose above it. Whether the ball is in the cup at the end is
:func:`~tasks.ball_in_cup.model.inside_cup`, no part of the cost.

Start: fixed, nothing drawn: the arm at its rest pose, the ball hanging still below the cup.
End: after ``max_steps`` control steps (3 s by default: a swing of the hanging ball takes 1.1 s).

Cups: the big one's inner diameter is twice the ball's (80 mm), the small one's 1.3 times (52
mm) (:data:`~tasks.ball_in_cup.model.CUP_RATIOS`); both 0.10 m deep. The toy's other constants
and their sources are :class:`~tasks.ball_in_cup.model.BallInCupConstants`'s.

Engine: pybullet, ``DIRECT`` mode only, one client per run, every call with its client.

- The arm is pybullet_data's KUKA iiwa (``kuka_iiwa/model.urdf``), its base fixed at the
  origin, its limits as that URDF gives them (300 N·m, 10 rad/s; the thesis's arm was a KUKA
  lightweight arm). The cup is fixed to its last link by a stick 0.1 m beyond the flange, its
  axis across the flange's, so the cup is upright when the flange points forward. Only the ball
  and the cup have collision shapes (the arm's are dropped). Contacts use Bullet's defaults
  (friction 0.5, no restitution: the MuJoCo models above use stiff, damped contacts, nearly
  without bounce); Bullet's drag on bodies is turned off.
- The ball is a sphere of its own (0.02 m, 0.021 kg). The string is massless and
  inextensible, a constraint on the ball's distance to the cup's bottom solved before each
  engine step (:func:`~tasks.ball_in_cup.model.string_force`), as dm_control models it (a
  tendon limited to 0.3 m). It stretches by 0.1 mm at most in the scripted catch (the cup at
  up to 3.7 m/s), and by 2.7 cm at most when random cup paths with moves of 0.25 m in 0.1 s
  whirl the ball at up to 37 m/s.
- Each control step (20 ms, dm_control's) is 10 engine steps of 2 ms (dm_control's time step).
  The scripted catch (:func:`~tasks.ball_in_cup.paths.scripted_catch`) catches at 2, 1 and 0.5
  ms alike (a reward of 0.993 at each), its ball in flight within 7 mm of the 0.5 ms path.
- Inverse kinematics (:meth:`BallInCupWorld.solve`): pybullet's damped least squares for the
  last link with the cup upright, on a bare arm in one more client, started from the run's
  current joint angles, 20 iterations pulled in the null space towards the rest pose (0, 0.2,
  0, -1.6, 0, π/2 - 1.8, 0) rad within the joints' limits, then 20 without that pull. The arm
  moves towards the solution no faster than 10 rad/s at its fastest joint, all joints slowed
  alike, and the motors (pybullet's position control, kp = 0.2) follow the line to it, one
  point per engine step, with its velocity fed forward. Held at targets 0.1 to 0.2 m from the
  rest position, the rim settles within 0.4 mm of four of five, 4.6 mm of the fifth.

Choices made after looking at outcomes, each against an alternative that failed a check:

- the string: a chain of 10 (or 2) light links on spherical joints, part of the arm's
  multibody, ran away to Bullet's velocity clamp under fast cup motions; a spherical joint with
  a prismatic one limited to the string's length spun up without bound once the ball passed
  near the pivot;
- the rest pose, for the joints' margins; the second, unpulled IK pass, after the null-space
  pull alone left the rim 0.7 to 9 mm off targets it could reach; slowing all joints alike,
  after clipping each to its limit tilted the cup by 9° on a fast move;
- the snapshot (:meth:`BallInCupWorld.save`): pybullet's ``saveState`` and ``saveBullet``
  do not give back the contacts Bullet carries between steps, and a run restored with its ball
  in the cup drifted from its original; a snapshot is the roll-out's actions, replayed;
- the scripted catch's via points: found by a search over this world that maximised the
  reward and the ball ending in the cup, averaged over perturbations of the via points. The
  nominal catch crosses the big cup's rim 8 mm from its centre; with every via point moved at
  random by up to 5 mm and 5 ms the ball still lands in 15 of 15 big-cup roll-outs and 13 of 15
  small-cup ones, by up to 1 cm and 10 ms in 9 and 5 of 15.

Batches: one client per run, so no solver ever handles two runs' contacts together; the IK
client's arm is set to the run's angles before each solve. A run's numbers are the same alone
or in a batch, and a saved run restored, in its own or another run's client, replays bit for
bit (``tests/test_ball_in_cup.py``). ``benchmarks/ball_in_cup_speed.py`` measured 9 roll-outs
of 3 s per second at B = 4 and 16 (6.5 at B = 1) on this project's 2-core machine, shared with
another job: 0.35 of what bare ``stepSimulation`` calls on the same world manage (26 roll-outs
per second); inverse kinematics and the string take most of the difference.

Keys (the teacher watches the arm from its side): RIGHT and LEFT move the cup forward and back
(x), UP and DOWN up and down (z), W and S to the arm's left and right (y).

Oracle: the scripted catch (:func:`~tasks.ball_in_cup.paths.scripted_catch`) at the roll-out's
phase, the path a simulated demonstrator copies (:attr:`BallInCup.reference`). The simulated
teacher watches the cup, as a person does (:class:`tasks.base.EffectorTask`): per axis, where the
rim is against where the scripted catch has it at the same moment, so that the cup's lag behind
its targets is corrected too.

Platform choices where the thesis is silent, made before any learning ran: 40 basis functions
(the fewest of 10, 15, 20, 25, 30 and 40 whose ridge fit of the scripted catch stays within
12 mm of it and catches the ball in both cups, a check of the representation, not of learning:
20 also caught, 21 mm off); the reach; COACH's e = 0.02 m per axis, the ball's radius, so that a
correction moves the cup by less than the big cup's margin around the ball, and β = 0.3 (chapter
4's).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, ClassVar

import numpy as np

from tasks.ball_in_cup import view
from tasks.ball_in_cup.engine import BallInCupWorld
from tasks.ball_in_cup.model import BallInCupConstants
from tasks.ball_in_cup.paths import scripted_catch
from tasks.base import FeatureGrid, FeedbackKey, LearningDefaults

#: Basis functions of the phase in the default policy.
BASIS_FUNCTIONS = 40
#: How far from its rest position the cup may be asked to go, per axis (m).
REACH = 0.3


@dataclass(frozen=True)
class BallInCup:
    """Ball in a cup with the big cup. See the module docstring.

    Attributes
    ----------
    constants : BallInCupConstants
        The toy, its cup and the drive; :class:`SmallBallInCup` has the small cup.
    max_steps : int
        Control steps per roll-out: 150, 3 s.
    speed : float
        Live pacing factor.
    """

    constants: BallInCupConstants = field(default_factory=BallInCupConstants)
    max_steps: int = 150
    speed: float = 1.0

    name = "ball-in-cup"
    return_label = "return (reward (5.8)-(5.9), −cost)"
    demonstrated = "path of the cup, seen from the side, in one go"  # the drawing screen's prompt
    state_dim = 20
    obs_dim = 4
    action_dim = 3
    action_names = ("forward", "left", "up")
    action_low, action_high = np.full(3, -REACH), np.full(3, REACH)
    #: The rim may overshoot its targets' reach a little on a fast move.
    obs_low, obs_high = np.array([0.0, *np.full(3, -2 * REACH)]), np.array([1.0, *np.full(3, 2 * REACH)])
    feedback_keys = (
        FeedbackKey("right", 0, +1, "cup forward (away from the arm's base)"),
        FeedbackKey("left", 0, -1, "cup back (towards the arm's base)"),
        FeedbackKey("up", 2, +1, "cup up"),
        FeedbackKey("down", 2, -1, "cup down"),
        FeedbackKey("w", 1, +1, "cup to the arm's left"),
        FeedbackKey("s", 1, -1, "cup to the arm's right"),
    )
    operation_keys = ()
    #: Discrete learners (none runs on this task in the thesis) choose among holding still and a
    #: move of the whole reach along each axis.
    discrete_actions = np.vstack([np.zeros(3), REACH * np.eye(3), -REACH * np.eye(3)])
    defaults: ClassVar[LearningDefaults] = LearningDefaults(
        FeatureGrid((np.linspace(0.0, 1.0, BASIS_FUNCTIONS),), kind="promp"),
        params={"coach": {"e": (0.02, 0.02, 0.02), "beta": 0.3}},
    )

    @property
    def dt(self) -> float:
        """s per control step."""
        return self.constants.control_period

    def times(self, phase: np.ndarray) -> np.ndarray:
        """s from the roll-out's start at which the action of each phase is reached: the end of its step."""
        return (np.rint(np.asarray(phase) * (self.max_steps - 1)) + 1) * self.dt

    @cached_property
    def reference(self) -> np.ndarray:
        """The scripted catch, one rim offset per control step, shape (T, 3): what a simulated
        demonstrator copies (its unit, the metre, is the demonstrator's size)."""
        return self.oracle(self.demonstration_obs)

    @property
    def demonstration_obs(self) -> np.ndarray:
        """The observations a demonstration's points are given at: the roll-out's phases, (T, 1)."""
        return np.linspace(0.0, 1.0, self.max_steps)[:, None]

    def oracle(self, obs: np.ndarray) -> np.ndarray:
        """The scripted catch's targets at each observed phase; shape (B, 3)."""
        return scripted_catch(self.times(obs[:, 0]))

    def effector(self, obs: np.ndarray) -> np.ndarray:
        """Where the rim is, as an offset from its rest; shape (B, 3)."""
        return obs[:, 1:4]

    def reference_effector(self, obs: np.ndarray) -> np.ndarray:
        """Where the scripted catch has the rim at the moment of each observation, a step before
        the target of its phase; shape (B, 3)."""
        return scripted_catch(self.times(obs[:, 0]) - self.dt)

    def to_pixels(self, offsets: np.ndarray, size: tuple[int, int]) -> np.ndarray:
        """Where the drawing screen shows cup offsets (…, 3), on a surface of ``size``
        (:func:`tasks.ball_in_cup.view.to_pixels`): a live demonstration is drawn there."""
        return view.to_pixels(offsets, size, REACH)

    def from_pixels(self, pixels: np.ndarray, size: tuple[int, int]) -> np.ndarray:
        """The cup offsets a drawing's pixels mean, in the side view's plane."""
        return view.from_pixels(pixels, size, REACH)

    def world(self, n_runs: int) -> BallInCupWorld:
        """B = ``n_runs`` runs, each at rest with its ball hanging still."""
        return BallInCupWorld(self, n_runs)

    def draw(self, surface: Any, state: np.ndarray) -> None:
        """The cup, the string and the ball from the side and from the front (:mod:`tasks.ball_in_cup.view`)."""
        view.draw(surface, state, self.constants)


@dataclass(frozen=True)
class SmallBallInCup(BallInCup):
    """Ball in a cup with the small cup, 1.3 times the ball's diameter."""

    constants: BallInCupConstants = field(default_factory=lambda: BallInCupConstants(cup="small"))

    name = "ball-in-cup-small"
