"""Live demonstrations: the participant draws the task's path with the mouse (thesis 5.5.1), and
the drawing becomes a demonstration stage's episode.

The drawing screen (:func:`study.live.inputs.record_drawing`) shows the reference in blue where
the task's view would draw it; the pen's samples are recorded as mouse events (window pixels,
their times), with one ``window`` event naming the surface's size, so that the same events give
the same path again when a later condition reuses them and when the session is replayed. The path
is the pen-down samples in the task's units (the view's pixels undone), resampled in time to
the task's points: the i-th point is where the pen was at the share i/(T - 1) of the drawing's
duration, so the participant's pace is kept, as a demonstration's is.
"""

from __future__ import annotations

import numpy as np

from study.interfaces import InputEvent
from study.live.inputs import Drawing
from study.participants.demonstrator import Demonstrations

#: The event that names the drawing surface's size, ``<width>,<height>``.
WINDOW = "window"


def drawing_events(drawing: Drawing, size: tuple[int, int]) -> list[InputEvent]:
    """The events a drawing is recorded as: the window's size, then each pen sample."""
    events = [InputEvent(0, float(drawing.points[0, 0]) if len(drawing.points) else 0.0, WINDOW,
                         f"{size[0]},{size[1]}", "size")]
    pen_was_down = False
    for t, x, y, pen in drawing.points:
        kind = "up" if not pen else ("move" if pen_was_down else "down")
        events.append(InputEvent(0, float(t), "mouse", f"{x:g},{y:g}", kind))
        pen_was_down = bool(pen)
    return events


def path_of(events: list[InputEvent], n_points: int, to_units) -> np.ndarray | None:
    """The demonstrated path of a drawing's events, (n_points, D) in the task's units (a symbol's,
    the cup's metres), through ``to_units(pixels (N, 2), size) -> (N, D)``; None for a drawing too
    short to be one (fewer than two samples, or no time between its first and last)."""
    size = next((tuple(int(v) for v in e.name.split(",")) for e in events if e.device == WINDOW), None)
    samples = np.array([(e.time, *(float(v) for v in e.name.split(","))) for e in events if e.device == "mouse"])
    if size is None or len(samples) < 2 or samples[-1, 0] <= samples[0, 0]:
        return None
    share = (samples[:, 0] - samples[0, 0]) / (samples[-1, 0] - samples[0, 0])
    points = to_units(samples[:, 1:], size)
    at = np.linspace(0.0, 1.0, n_points)
    return np.column_stack([np.interp(at, share, points[:, d]) for d in range(points.shape[1])])


class DrawnDemonstrations(Demonstrations):
    """The demonstrations of a live participant (or of a replay), B = 1: each episode's path,
    given before the episode (:attr:`drawn`), is its actions, one point per step."""

    def __init__(self, n_points: int, dims: int):
        super().__init__(1, n_points, dims)
        self.drawn: dict[int, np.ndarray] = {}

    def start_episode(self, run: int, rng: np.random.Generator, episode: int) -> None:
        self.paths[0], self.step[0] = self.drawn[episode], 0
