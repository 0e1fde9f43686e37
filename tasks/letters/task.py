"""Writing a symbol with an arm (thesis 5.5.1, Figures 5.4-5.12, Tables 5.1-5.2).

"A user interface was used to visually indicate on a screen a reference letter to be drawn",
the participant's demonstrations gave "an initial Cartesian policy, parametrized as Equation
(5.3)", and the participant then corrected it with COACH (Algorithm 5.1), "a keyboard with two
keys for correcting along the x axis, and two keys for correcting along the y axis" (5.5.1).

=====  =====================================  ======
index  observation                            range
=====  =====================================  ======
0      phase of the stroke: step / (T - 1)    [0, 1]
=====  =====================================  ======

The policy is a movement primitive of the pen's path in the writing plane, x_t = g(z_t)ᵀw (5.3),
over the phase: the default feature map is a ProMP basis of 25 normalised Gaussians of the phase
(:class:`study.approximators.primitives.TimeBasis`), so COACH's features are the basis functions
of the phase (5.4) and its update is Algorithm 5.1's.

Action: the point the pen is asked for, (x, y) in the symbol's units: the reference symbols lie
in the unit box (:mod:`tasks.letters.symbols`), x to the right, y up the page, and points may be
asked for half a box beyond it. The unit box is placed on a horizontal writing plane in front of
the arm, up the page pointing away from the base. Each step, pybullet's inverse kinematics
places the arm (:mod:`tasks.letters.engine`), and the pen's position, projected back onto the
plane, is the stroke's next point. A 3-DoF arm cannot turn its pen, and nothing here asks either
arm to: only the position is requested.

Episode: one stroke of ``max_steps`` = 100 points, 0.05 s apart (5 s to write a symbol, live).
Reward: 0 at every step but the last, where it is minus the stroke's error to the reference
symbol (resampled to as many points): the Euclidean distance after dynamic time warping, in the
symbol's units, the error of 5.5.1. An episode's return is minus its error.

Keys: RIGHT and LEFT ask for more or less x (move the pen right or left), UP and DOWN for more
or less y (up or down the page).

Oracle: the reference symbol at the stroke's phase, at constant speed along its length, what a
teacher compares the pen with. The arms (:data:`ARMS`):

- ``letters-3dof``: the three-servo arm of chapter 4 (:mod:`tasks.arm_ik`), writing a 6 cm symbol
  4 cm above its base's plane, 12 cm in front of it (the middle of its reach);
- ``letters-6dof``: pybullet_data's xArm 6 (``xarm/xarm6_robot.urdf``, 6 revolute joints), standing
  in for the thesis's UR5, writing a 12 cm symbol 10 cm up, 30 cm in front of its base.

Platform choices where the thesis is silent: the basis (25 functions), the stroke's points and
pace, the writing areas, COACH's e = 0.05 symbol units (a twentieth of the symbol; the chapter-4
rule of half the action range would move the pen by a whole symbol) and β = 0.3 (chapter 4's).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pybullet_data

from tasks.arm_ik.engine import URDF as ARM3_URDF
from tasks.base import FeatureGrid, FeedbackKey, LearningDefaults
from tasks.letters import view
from tasks.letters.engine import LettersWorld
from tasks.letters.symbols import SYMBOLS, along, reference

#: Basis functions of the phase in the default policy.
BASIS_FUNCTIONS = 25
#: How far beyond the unit box a point may be asked for, in symbol units.
MARGIN = 0.5


@dataclass(frozen=True)
class Arm:
    """A writing arm: its URDF, the joints the inverse kinematics drives, the pen's link, its rest
    pose and its writing area (centre in metres, symbol size in metres)."""

    urdf: str
    joints: tuple[int, ...]
    effector: int
    rest: tuple[float, ...]
    centre: tuple[float, float, float]
    size: float


ARMS = {
    "3dof": Arm(str(ARM3_URDF), (0, 1, 2), 3, (0.0, 0.5, 1.5), (0.12, 0.0, 0.04), 0.06),
    "6dof": Arm(str(Path(pybullet_data.getDataPath()) / "xarm" / "xarm6_robot.urdf"), (1, 2, 3, 4, 5, 6), 6,
                (0.0, 0.0, -1.0, 0.0, 1.0, 0.0), (0.30, 0.0, 0.10), 0.12),
}


@dataclass(frozen=True)
class Letters:
    """Writing ``symbol`` with an arm. See the module docstring.

    Attributes
    ----------
    symbol : str
        One of :data:`tasks.letters.symbols.SYMBOLS`.
    max_steps : int
        Points per stroke.
    speed : float
        Live pacing factor.
    """

    symbol: str = "a"
    max_steps: int = 100
    speed: float = 1.0

    arm: ClassVar[Arm]
    return_label = "return (−error to the symbol after time warping)"
    demonstrated = "symbol"  # what a live participant draws: the drawing screen's prompt
    dt = 0.05  # s per point of the stroke
    obs_dim = 1
    action_dim = 2
    action_names = ("x", "y")
    action_low = np.full(2, -MARGIN)
    action_high = np.full(2, 1.0 + MARGIN)
    obs_low, obs_high = np.zeros(1), np.ones(1)
    feedback_keys = (
        FeedbackKey("right", 0, +1, "more x: move the pen to the right"),
        FeedbackKey("left", 0, -1, "less x: move the pen to the left"),
        FeedbackKey("up", 1, +1, "more y: move the pen up the page"),
        FeedbackKey("down", 1, -1, "less y: move the pen down the page"),
    )
    operation_keys = ()
    #: Discrete learners (none runs on this task in the thesis) choose among the box's corners and centre.
    discrete_actions = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [0.5, 0.5]])
    defaults: ClassVar[LearningDefaults] = LearningDefaults(
        FeatureGrid((np.linspace(0.0, 1.0, BASIS_FUNCTIONS),), kind="promp"),
        params={"coach": {"e": (0.05, 0.05), "beta": 0.3}},
    )

    def __post_init__(self) -> None:
        if self.symbol not in SYMBOLS:
            raise ValueError(f"unknown symbol {self.symbol!r}; the symbols are {', '.join(SYMBOLS)}")

    @property
    def state_dim(self) -> int:
        """Step, joints, pen (3) and the stroke so far (T × 2) (:class:`LettersWorld`)."""
        return 1 + len(self.arm.joints) + 3 + 2 * self.max_steps

    @cached_property
    def reference(self) -> np.ndarray:
        """The symbol as ``max_steps`` points equally spaced along it, in symbol units."""
        return reference(self.symbol, self.max_steps)

    @property
    def demonstration_obs(self) -> np.ndarray:
        """The observations a demonstration's points are given at: the stroke's phases, (T, 1)."""
        return np.linspace(0.0, 1.0, self.max_steps)[:, None]

    def to_world(self, point: np.ndarray) -> np.ndarray:
        """A point of the symbol's plane (2,) in metres (3,)."""
        cx, cy, cz = self.arm.centre
        return np.array([cx + (point[1] - 0.5) * self.arm.size, cy - (point[0] - 0.5) * self.arm.size, cz])

    def to_symbol(self, position: np.ndarray) -> np.ndarray:
        """A position in metres (3,) projected onto the symbol's plane, in symbol units (2,)."""
        cx, cy, _ = self.arm.centre
        return np.array([0.5 - (position[1] - cy) / self.arm.size, 0.5 + (position[0] - cx) / self.arm.size])

    def oracle(self, obs: np.ndarray) -> np.ndarray:
        """The reference symbol at each phase (B, 1), at constant speed along it; shape (B, 2)."""
        return along(self.reference, obs[:, 0])

    def to_pixels(self, points: np.ndarray, size: tuple[int, int]) -> np.ndarray:
        """Where the view draws points of the symbol's plane on a surface of ``size``: where a
        participant's drawing of them lies (a live demonstration, :mod:`study.live.demonstrations`)."""
        return view.to_pixels(points, size, MARGIN)

    def from_pixels(self, pixels: np.ndarray, size: tuple[int, int]) -> np.ndarray:
        """The points of the symbol's plane the view draws at ``pixels``."""
        return view.from_pixels(pixels, size, MARGIN)

    def world(self, n_runs: int) -> LettersWorld:
        return LettersWorld(self, n_runs)

    def draw(self, surface: Any, state: np.ndarray) -> None:
        """The writing plane: the reference in blue, the stroke so far in red, the pen."""
        view.draw(surface, state, self)


@dataclass(frozen=True)
class Letters3DoF(Letters):
    arm: ClassVar[Arm] = ARMS["3dof"]
    name = "letters-3dof"


@dataclass(frozen=True)
class Letters6DoF(Letters):
    arm: ClassVar[Arm] = ARMS["6dof"]
    name = "letters-6dof"
