"""The simulated demonstrator: a stand-in for a participant who draws a symbol with the mouse.

The writing experiments (thesis 5.5.1) begin with five demonstrations of each symbol, drawn by the
participant over the reference shown on screen; they give the initial movement primitive. Live,
they come from the mouse recorder (:class:`study.live.inputs.DrawingRecorder`); here, from a
model of how a person's copies of one symbol differ from it and from each other.

The model, per demonstration of a reference path p(u) (u in [0, 1] along its length)
-------------------------------------------------------------------------------------
1. **Time warping.** A person does not draw at constant speed. The pen's progress along the
   path is u(t) = ∫₀ᵗ v / ∫₀¹ v, with the speed v(t) = exp(σ_w n(t)), n a smooth unit Gaussian
   process (white noise smoothed over ``smoothing`` of the movement, rescaled to unit variance):
   some stretches quick, some slow, the order kept.
2. **Size and place.** The copy is scaled about the reference's centre by exp(σ_s z) and moved by
   an offset of σ_o z per axis (z standard normal): copies come out a little larger or smaller
   and a little off the template.
3. **Tremor.** Each point is displaced by σ_t n(t) per axis, n another smooth unit process:
   the small, slow wobble of a hand-held pen at the mouse's sampling rate.

Every parameter is in units of the symbol's size (the side of its box), so one set serves any
writing area; for ball in a cup, whose path is a kinesthetic demonstration of the cup's movement,
the unit is the metre. The thesis describes none of this; the defaults of :class:`DemonstratorParams`
are assumptions, fixed before any run: copies within a few percent of the template in size and
place, speed varying by about ±20%, tremor about 1% of the symbol.

**Randomness.** Each demonstration draws, from the run's generator and in this order: the speed
noise (n_points), the scale (1), the offset (D) and the tremor (n_points × D), for a path of D
dimensions (2 for a symbol, 3 for the cup's path of ball in a cup).
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from annotated_types import Ge, Gt, Le
from pydantic.dataclasses import dataclass

from study.interfaces import PARAMETERS, Number
from tasks.letters.symbols import along


@dataclass(frozen=True, config=PARAMETERS)
class DemonstratorParams:
    """How a simulated participant's demonstrations differ from the reference symbol."""

    time_warp: Annotated[Number, Ge(0)] = 0.2
    """σ_w: the spread of the log of the pen's speed along the stroke."""
    scale: Annotated[Number, Ge(0)] = 0.05
    """σ_s: the spread of the log of the copy's size."""
    offset: Annotated[Number, Ge(0)] = 0.03
    """σ_o: the spread of the copy's displacement per axis, in symbol sizes."""
    tremor: Annotated[Number, Ge(0)] = 0.01
    """σ_t: the spread of the pen's wobble per axis, in symbol sizes."""
    smoothing: Annotated[Number, Gt(0), Le(1)] = 0.05
    """The time scale of the speed noise and the tremor, as a share of the movement."""


def smooth_noise(rng: np.random.Generator, n_points: int, smoothing: float, dims: int = 1) -> np.ndarray:
    """A smooth Gaussian process of unit variance at ``n_points`` equally spaced times in [0, 1]:
    white noise convolved with a Gaussian of standard deviation ``smoothing`` (circularly, so the
    ends are as smooth as the middle), shape (n_points, dims)."""
    white = rng.standard_normal((n_points, dims))
    lag = np.minimum(np.arange(n_points), n_points - np.arange(n_points)) / max(n_points - 1, 1)
    kernel = np.exp(-0.5 * (lag / smoothing) ** 2)
    smooth = np.real(np.fft.ifft(np.fft.fft(white, axis=0) * np.fft.fft(kernel)[:, None], axis=0))
    return smooth / np.sqrt((kernel ** 2).sum())


def demonstrate(reference: np.ndarray, size: float, params: DemonstratorParams, rng: np.random.Generator,
                n_points: int) -> np.ndarray:
    """One demonstration of ``reference`` (equally spaced points of D dimensions, a symbol
    ``size`` wide), as ``n_points`` points equally spaced in time, shape (n_points, D)."""
    speed = np.exp(params.time_warp * smooth_noise(rng, n_points, params.smoothing)[:, 0])
    progress = np.concatenate([[0.0], np.cumsum(speed[:-1])])
    copy = along(reference, progress / progress[-1])
    centre = reference.mean(axis=0)
    scale = np.exp(params.scale * rng.standard_normal())
    dims = reference.shape[1]
    offset = size * params.offset * rng.standard_normal(dims)
    tremor = size * params.tremor * smooth_noise(rng, n_points, params.smoothing, dims=dims)
    return centre + scale * (copy - centre) + offset + tremor


def demonstrations(reference: np.ndarray, size: float, params: DemonstratorParams, rng: np.random.Generator,
                   count: int, n_points: int) -> np.ndarray:
    """``count`` demonstrations (:func:`demonstrate`), shape (count, n_points, D)."""
    return np.stack([demonstrate(reference, size, params, rng, n_points) for _ in range(count)])


class Demonstrations:
    """Participants' demonstrations as a :class:`study.interfaces.FeedbackSource` (kind
    ``demonstration``): each run's path of this episode, set when the episode starts
    (:meth:`start_episode`, by a subclass). In a demonstration stage the path's points are the
    episode's actions, one per step; with the imitation learner the participant demonstrates
    after watching the episode, and the learner fits the path then (:meth:`demonstration`).

    Parameters
    ----------
    n_runs, n_points, dims : int
        B, and the path's T points of D dimensions.
    """

    kind = "demonstration"

    def __init__(self, n_runs: int, n_points: int, dims: int):
        self.paths = np.zeros((n_runs, n_points, dims))
        self.step = np.zeros(n_runs, dtype=int)

    def demonstration(self, run: int) -> np.ndarray:
        """The run's demonstration of this episode, shape (T, D)."""
        return self.paths[run].copy()

    def feedback(self, obs: np.ndarray, action: np.ndarray) -> np.ndarray:
        """Each run's demonstrated point for this step, shape (B, D)."""
        points = self.paths[np.arange(len(self.paths)), np.minimum(self.step, self.paths.shape[1] - 1)]
        self.step += 1
        return points

    def end_episode(self, run: int, episode_return: float) -> None:
        """Nothing to update: each demonstration is given afresh."""

    def snapshot(self, run: int) -> dict[str, np.ndarray]:
        """Nothing: a demonstration is given at its episode's start, and snapshots come at the ends."""
        return {}

    def restore(self, run: int, snapshot: dict[str, np.ndarray]) -> None:
        """Nothing to restore (:meth:`snapshot`)."""


class SimulatedDemonstrators(Demonstrations):
    """Simulated participants demonstrating the task: at each episode's start, each run's
    participant draws one copy of the task's reference (:func:`demonstrate`, from the run's
    generator).

    Parameters
    ----------
    params : DemonstratorParams
    reference : array, shape (T, D)
        The task's path to copy, one point per step, in the action's units (the writing tasks'
        symbol, whose size is 1 in its units; ball in a cup's scripted catch, in metres).
    n_runs : int
    """

    def __init__(self, params: DemonstratorParams, reference: np.ndarray, n_runs: int):
        self.params = params
        self.reference = np.asarray(reference, dtype=float)
        super().__init__(n_runs, *self.reference.shape)

    def start_episode(self, run: int, rng: np.random.Generator, episode: int) -> None:
        self.paths[run] = demonstrate(self.reference, 1.0, self.params, rng, len(self.reference))
        self.step[run] = 0
