"""The human response delay, and the credit assigner built on it (thesis 3.2, eqs. 3.2-3.3).

A person reacts to what they saw some time ago. The delay density pdf_delay gives how long; the
credit of the step k control periods back is the delay's probability of falling in that step,

    c_k = ∫_{kT}^{(k+1)T} pdf_delay(x) dx,        Σ_k c_k ≈ 1,                  (3.2), (3.3)

with T the wall-clock control period (the task's dt divided by its speed factor). A faster
simulation has a shorter T, so the same delay covers more steps.

Named densities
---------------
``"tamer-uniform"`` (the default for people)
    Uniform on [0.2, 0.6] s: the density TAMER used for Mountain Car (Knox & Stone, "Interactively
    shaping agents via human reinforcement: the TAMER framework", K-CAP 2009; the thesis says its
    credit assigner uses TAMER's densities, 3.2.1). Known from secondary sources (the pyirl TAMER
    port cites the same interval); Deep TAMER (Warnell et al. 2018) widened it to [0.2, 4] s.
``"tamer-gamma"``
    Gamma with shape 2 and scale 0.28 s, TAMER's density for Tetris (same paper).
``"none"``
    No delay: all the credit falls on the step just executed. This is the thesis's own simulated
    teacher (3.18), which judges the current state.

Parametric densities
--------------------
A delay fitted to one person (``study calibrate``) is written with its parameters, in seconds:
``"uniform(low=0.2, high=0.6)"``, ``"lognormal(median=0.4, sigma=0.3)"`` (log-normal reaction
times are the usual summary of simple reaction-time data, e.g. Ulrich & Miller 1993) and
``"gamma(shape=2, scale=0.28)"``.
"""

from __future__ import annotations

import re
from functools import lru_cache
from typing import Annotated

import numba
import numpy as np
from pydantic import AfterValidator
from scipy import stats

DELAY_DENSITIES = {
    "none": None,
    "tamer-uniform": stats.uniform(loc=0.2, scale=0.4),
    "tamer-gamma": stats.gamma(a=2.0, scale=0.28),
}

#: The parametric families, each with its parameters in the order a spec names them.
DELAY_FAMILIES = {
    "uniform": (("low", "high"), lambda low, high: stats.uniform(loc=low, scale=high - low)),
    "lognormal": (("median", "sigma"), lambda median, sigma: stats.lognorm(s=sigma, scale=median)),
    "gamma": (("shape", "scale"), lambda shape, scale: stats.gamma(a=shape, scale=scale)),
}

_SPEC = re.compile(r"^\s*(\w+)\s*\((.*)\)\s*$")

#: The delay of a person's feedback, for a live participant's credit: TAMER's density.
PERSON_DELAY = "tamer-uniform"

#: Probability mass beyond the credit window; a density with an infinite tail is cut there.
TAIL_MASS = 1e-3


def credits(delay: str, period: float) -> np.ndarray:
    """Credits c_k of the steps k = 0, 1, ... control periods back (3.2).

    Parameters
    ----------
    delay : str
        A name in :data:`DELAY_DENSITIES`.
    period : float
        Wall-clock seconds per control step.

    Returns
    -------
    array, shape (n,)
        ``c[0]`` belongs to the step just executed; n spans the density's support up to
        :data:`TAIL_MASS`.

    Examples
    --------
    Cart-Pole at 1× (T = 0.02 s): U(0.2, 0.6) s covers the 20 steps 10 to 29 back, 0.05 each.

    >>> c = credits("tamer-uniform", 0.02)
    >>> (np.flatnonzero(c)[[0, -1]], c.max().round(4))
    (array([10, 29]), np.float64(0.05))
    """
    density = _density(delay)
    if density is None:
        return np.ones(1)
    n = int(np.ceil(density.ppf(1 - TAIL_MASS) / period))
    edges = density.cdf(period * np.arange(n + 1))
    c = np.diff(edges)
    return c[: np.flatnonzero(c > 0)[-1] + 1]


def delay_steps(delay: str, period: float, u: np.ndarray) -> np.ndarray:
    """Reaction delays in control steps, drawn by inverting the delay's CDF at uniforms ``u``.

    The delay falls in step k exactly when its credit is c_k, so a simulated teacher with this
    delay and a learner crediting with :func:`credits` agree; delays beyond the credit window
    are clipped to its last step.
    """
    density = _density(delay)
    if density is None:
        return np.zeros(np.shape(u), dtype=int)
    window = len(credits(delay, period))
    return np.minimum(np.floor(density.ppf(u) / period).astype(int), window - 1)


def delay_spec(family: str, **parameters: float) -> str:
    """The spec of a parametric delay, as a protocol or a profile writes it.

    >>> delay_spec("lognormal", median=0.4, sigma=0.3)
    'lognormal(median=0.4, sigma=0.3)'
    """
    return f"{family}({', '.join(f'{name}={float(value):.6g}' for name, value in parameters.items())})"


def delay_family(delay: str) -> tuple[str, dict[str, float]] | None:
    """A parametric delay's family and parameters, in seconds; None for a named density.

    >>> delay_family("lognormal(median=0.4, sigma=0.3)")
    ('lognormal', {'median': 0.4, 'sigma': 0.3})
    """
    _density(delay)
    match = _SPEC.match(delay) if delay not in DELAY_DENSITIES else None
    return None if match is None else (match.group(1), dict(_parameter(delay, part) for part in match.group(2).split(",")))


def check_delay(delay: str) -> str:
    """``delay`` if it names a density or specifies a parametric one, else one clear error."""
    _density(delay)
    return delay


#: A delay density's name or parametric spec, checked where a protocol is read.
Delay = Annotated[str, AfterValidator(check_delay)]


@lru_cache(maxsize=256)
def _density(delay: str):
    if delay in DELAY_DENSITIES:
        return DELAY_DENSITIES[delay]
    match = _SPEC.match(delay)
    family = match and DELAY_FAMILIES.get(match.group(1))
    if not family:
        forms = ", ".join(f"{f}({', '.join(f'{n}=…' for n in names)})" for f, (names, _) in DELAY_FAMILIES.items())
        raise ValueError(f"unknown delay density {delay!r}; name one of {sorted(DELAY_DENSITIES)} or give {forms}")
    names, make = family
    given = dict(_parameter(delay, part) for part in match.group(2).split(",") if part.strip())
    if set(given) != set(names):
        raise ValueError(f"delay {delay!r}: {match.group(1)} takes {', '.join(names)} (in seconds), got {', '.join(given) or 'none'}")
    if any(value <= 0 for value in given.values()) or given.get("high", 1) <= given.get("low", 0):
        raise ValueError(f"delay {delay!r}: the parameters must be positive (and low < high)")
    return make(**given)


def _parameter(delay: str, part: str) -> tuple[str, float]:
    name, _, value = part.partition("=")
    try:
        return name.strip(), float(value)
    except ValueError:
        raise ValueError(f"delay {delay!r}: {part.strip()!r} is not name=number") from None


class History:
    """The last ``length`` steps of every run of a batch, in a ring of arrays: what the credit
    assigner and a delayed observer look back on.

    Every run records one row per control step (:meth:`push`); :meth:`start_episode` clears a
    run's rows, so no credit and no recollection reaches back into an earlier episode.

    Parameters
    ----------
    n_runs, length : int
    columns : tuple, or (tuple, dtype)
        Each column's name and the shape of one step's value per run (float, unless a dtype is
        given), e.g. ``features=(F,)``, ``action=((), int)``.

    Attributes
    ----------
    steps : array of int, shape (B,)
        Steps recorded in each run's episode so far.

    Examples
    --------
    >>> h = History(1, 3, x=())
    >>> for value in (1.0, 2.0, 3.0, 4.0):
    ...     h.push(x=np.array([value]))
    >>> h.credited("x", np.array([0.5, 0.25, 0.25])).tolist()  # 0.5·4 + 0.25·3 + 0.25·2
    [3.25]
    """

    def __init__(self, n_runs: int, length: int, **columns: tuple | tuple[tuple, type]):
        self.length = length
        self.rows = {}
        for name, spec in columns.items():
            shape, dtype = spec if len(spec) == 2 and isinstance(spec[1], type) else (spec, float)
            self.rows[name] = np.zeros((n_runs, length, *shape), dtype)
        self.t = 0  # steps pushed since the history was made: every run pushes every step
        self.steps = np.zeros(n_runs, dtype=int)

    def start_episode(self, run: int) -> None:
        """Forget the run's steps."""
        for rows in self.rows.values():
            rows[run] = 0
        self.steps[run] = 0

    def push(self, **values: np.ndarray) -> None:
        """Record this step's values of every run (shape (B, ...) per column given)."""
        self.t += 1
        for name, value in values.items():
            self.rows[name][:, self.t % self.length] = value
        self.steps += 1

    def set_latest(self, name: str, value: np.ndarray) -> None:
        """Set a column of the step pushed last, decided after it was pushed."""
        self.rows[name][:, self.t % self.length] = value

    def back(self, name: str, k: np.ndarray) -> np.ndarray:
        """The column's values k = 0, 1, … steps before the latest, shape (B, len(k), ...)."""
        return self.rows[name][:, (self.t - k) % self.length]

    def credited(self, name: str, credit: np.ndarray) -> np.ndarray:
        """Σ_k c_k x_{t-k} over the column, shape (B, ...) (3.9).

        Parameters
        ----------
        credit : array, shape (length,)
            c_k for k = 0 … length-1 steps back (:func:`credits`).
        """
        k, rows = np.flatnonzero(credit), self.rows[name]
        if rows.dtype == float and len(k):
            flat = rows.reshape(*rows.shape[:2], -1)
            return _credited(flat, (self.t - k) % self.length, credit[k]).reshape(len(rows), *rows.shape[2:])
        weights = credit[k].reshape(1, -1, *[1] * (rows.ndim - 2))
        return (weights * self.back(name, k)).sum(axis=1)

    def recall(self, name: str, delay: np.ndarray) -> np.ndarray:
        """Each run's value ``delay`` steps before the latest (meaningless where not :meth:`seen`):
        ``delay`` of shape (B,) gives shape (B, ...); of shape (B, K), K steps a run, (B, K, ...).
        Every delay below ``length``."""
        rows, delays = self.rows[name], np.asarray(delay) if np.ndim(delay) == 2 else np.asarray(delay)[:, None]
        if rows.dtype != float:
            recalled = rows[np.arange(len(delays))[:, None], (self.t - delays) % self.length]
        else:
            flat = rows.reshape(*rows.shape[:2], -1)
            recalled = _recalled(flat, self.t, delays, self.length).reshape(*delays.shape, *rows.shape[2:])
        return recalled if np.ndim(delay) == 2 else recalled[:, 0]

    def seen(self, delay: np.ndarray) -> np.ndarray:
        """Whether the step ``delay`` before the latest belongs to the run's episode; shape (B,)."""
        return delay < self.steps

    def credit_in_episode(self, credit: np.ndarray) -> np.ndarray:
        """The share of the credit that falls on steps of each run's episode, shape (B,): exactly
        1 once the episode is longer than the credit window."""
        inside = np.arange(len(credit))[None, :] < self.steps[:, None]
        return np.where(self.steps >= len(credit), 1.0, (inside * credit).sum(axis=1) / credit.sum())


@numba.njit(cache=True)
def _credited(rows: np.ndarray, slots: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Σ_k weights[k]·rows[:, slots[k]] summed k by k, as numpy sums a middle axis: the same
    numbers as :meth:`History.credited`'s broadcast (tested), without its (B, k, X) temporaries.
    rows (B, length, X) -> (B, X)."""
    runs, _, width = rows.shape
    out = np.empty((runs, width))
    for b in range(runs):
        for i in range(width):
            out[b, i] = weights[0] * rows[b, slots[0], i]
        for k in range(1, len(slots)):  # row by row, each element's sum still in k's order
            for i in range(width):
                out[b, i] = out[b, i] + weights[k] * rows[b, slots[k], i]
    return out


@numba.njit(cache=True)
def _recalled(rows: np.ndarray, t: int, delay: np.ndarray, length: int) -> np.ndarray:
    """rows[b, (t - delay[b, k]) mod length] for every run b and k: :meth:`History.recall`'s gather
    without its index arrays; rows (B, length, X), delay (B, K) -> (B, K, X)."""
    out = np.empty((rows.shape[0], delay.shape[1], rows.shape[2]))
    for b in range(rows.shape[0]):
        for k in range(delay.shape[1]):
            slot = (t - delay[b, k]) % length  # Python's modulo, as numpy's: never negative
            for i in range(rows.shape[2]):
                out[b, k, i] = rows[b, slot, i]
    return out
