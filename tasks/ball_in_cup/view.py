"""The participant's view of ball in a cup: the cup, its string and the ball, drawn from the state;
and the drawing screen's frame, where a live participant demonstrates the cup's path.

Two panels: the side (x to the right, z up), where the swing is seen, and the front, as the
thesis's teacher sat "in front of the robot" (y to the right as the teacher sees it, z up),
where depth is lost. The arm is drawn as a grey line from its base to the cup's bottom; the
cup as its wall's outline along its axis, the rim's plane in blue.

A demonstration is drawn in the side view of the cup's offsets from rest (:func:`to_pixels`):
forward to the right, up the screen, the reach's square filling the surface's shorter side; the
drawing moves the cup in that plane, never sideways.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tasks.ball_in_cup.engine import AXIS, BALL, RIM
from tasks.ball_in_cup.model import BallInCupConstants

BACKGROUND, FLOOR, ARM, CUP, RIM_LINE, STRING, BALL_COLOUR = ((255, 255, 255), (215, 215, 215), (150, 150, 150),
                                                               (202, 152, 101), (60, 90, 200), (90, 90, 90),
                                                               (200, 40, 40))
#: Each panel shows this box of the arm's frame, in metres: x or y from -0.2 to 1.2, z from -0.1 to 1.3.
LOW, SPAN = -0.2, 1.4


def project(points: np.ndarray, panel: tuple[int, int, int, int], across: int) -> np.ndarray:
    """Points (…, 3) in metres to pixels of ``panel`` (left, top, width, height): coordinate
    ``across`` (0: x, the side; 1: y, mirrored, the front) to the right and z up."""
    left, top, width, height = panel
    scale = min(width, height) / SPAN
    horizontal = points[..., across] if across == 0 else 0.5 * SPAN + LOW - points[..., across]
    return np.stack([left + scale * (horizontal - LOW), top + height - scale * (points[..., 2] - LOW)], axis=-1)


def draw(surface: Any, state: np.ndarray, constants: BallInCupConstants) -> None:
    """One run's state (:class:`tasks.ball_in_cup.engine.BallInCupWorld`) in both panels."""
    import pygame

    width, height = surface.get_size()
    surface.fill(BACKGROUND)
    rim, axis, ball = state[RIM], state[AXIS], state[BALL]
    bottom = rim - constants.cup_height * axis
    side = np.cross(axis, [0.0, 1.0, 0.0]) if abs(axis[1]) < 0.9 else np.cross(axis, [1.0, 0.0, 0.0])
    side *= constants.cup_inner_radius / np.linalg.norm(side)
    for across, panel in enumerate(((0, 0, width // 2, height), (width // 2, 0, width - width // 2, height))):
        def pixel(point: np.ndarray) -> list[float]:
            return project(np.asarray(point, dtype=float), panel, across).tolist()

        pygame.draw.line(surface, FLOOR, pixel([LOW, LOW, 0.0]) if across == 0 else pixel([0.0, 0.5, 0.0]),
                         pixel([LOW + SPAN, LOW + SPAN, 0.0]) if across == 0 else pixel([0.0, -0.9, 0.0]), 1)
        pygame.draw.line(surface, ARM, pixel([0.0, 0.0, 0.0]), pixel(bottom), 4)
        pygame.draw.line(surface, STRING, pixel(bottom), pixel(ball), 1)
        outline = [rim + side, bottom + side, bottom - side, rim - side]
        pygame.draw.lines(surface, CUP, False, [pixel(p) for p in outline], 3)
        pygame.draw.line(surface, RIM_LINE, pixel(rim + side), pixel(rim - side), 1)
        radius = max(2, int(min(panel[2], panel[3]) / SPAN * constants.ball_radius))
        pygame.draw.circle(surface, BALL_COLOUR, [int(v) for v in pixel(ball)], radius)


def to_pixels(offsets: np.ndarray, size: tuple[int, int], reach: float) -> np.ndarray:
    """Cup offsets (…, 3) in metres to the drawing screen's pixels (…, 2): x to the right, z up,
    the square of ±``reach`` centred on a surface of ``size``."""
    scale = min(size) / (2 * reach)
    return np.stack([size[0] / 2 + scale * offsets[..., 0], size[1] / 2 - scale * offsets[..., 2]], axis=-1)


def from_pixels(pixels: np.ndarray, size: tuple[int, int], reach: float) -> np.ndarray:
    """The offsets (…, 3) a drawing's pixels (…, 2) mean: :func:`to_pixels` undone, y = 0."""
    pixels = np.asarray(pixels, dtype=float)
    scale = min(size) / (2 * reach)
    x, z = (pixels[..., 0] - size[0] / 2) / scale, (size[1] / 2 - pixels[..., 1]) / scale
    return np.stack([x, np.zeros_like(x), z], axis=-1)
