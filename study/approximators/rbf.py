"""Gaussian RBF grids: the feature vector f(s) of the linear models P(s) = wᵀf and H(s) = vᵀf.

Each state dimension d has centres c_d and width σ_d (the spacing between its centres). A state's
membership in centre k of dimension d is exp(-(s_d - c_dk)² / 2σ_d²), normalised over the
centres of that dimension; the features are all products of one membership per dimension, so a
4×4×4×4 grid gives 256 features that sum to 1 (as in the thesis group's ``linear_RBFs.py``).
Normalised memberships make P an interpolation between the weights of the nearest centres, which
saturates beyond the outermost centres instead of decaying to zero.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numba
import numpy as np

from study.approximators.summation import BLOCK, block_dot, pairwise_dot, scratch


@dataclass(frozen=True)
class RBFGrid:
    """A tensor-product grid of normalised Gaussian memberships.

    Attributes
    ----------
    centres : tuple of arrays
        The centres of each state dimension, in the state's units.
    """

    centres: tuple[np.ndarray, ...]

    @property
    def widths(self) -> np.ndarray:
        """σ per dimension: the spacing between neighbouring centres."""
        return np.array([c[1] - c[0] for c in self.centres])

    @cached_property
    def n_features(self) -> int:
        return int(np.prod([len(c) for c in self.centres]))

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """Features of a batch of observations.

        Parameters
        ----------
        obs : array, shape (B, n)

        Returns
        -------
        array, shape (B, F), rows summing to 1

        The numbers of :func:`gaussian_memberships` per dimension and their :func:`tensor_product`
        to the bit (tested), in two compiled loops around numpy's exponential (which a compiled
        loop would round otherwise on a machine where numpy's is vectorised).
        """
        centres, widths, starts = self._layout
        shifted = _shifted_exponents(np.asarray(obs, dtype=float), centres, widths, starts)
        return _normalised_products(np.exp(shifted), starts, self.n_features)

    @cached_property
    def _layout(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every dimension's centres end to end, each centre's width, and where each dimension starts."""
        widths = [np.full(len(c), w) for c, w in zip(self.centres, self.widths)]
        starts = np.cumsum([0] + [len(c) for c in self.centres])
        return np.concatenate(self.centres).astype(float), np.concatenate(widths), starts


def gaussian_memberships(x: np.ndarray, centres: np.ndarray, width: float | np.ndarray) -> np.ndarray:
    """exp(-(x - c)² / 2σ²) per centre, normalised: shape (B,) -> (B, m), rows summing to 1.

    σ is one width for every centre, or one per centre (shape (m,)).
    """
    z = -0.5 * ((x[:, None] - centres) / width) ** 2
    # Shifting by the row maximum keeps far-away states from underflowing to 0/0.
    m = np.exp(z - z.max(axis=1, keepdims=True))
    return m / m.sum(axis=1, keepdims=True)


@numba.njit(cache=True, error_model="numpy")
def _shifted_exponents(obs: np.ndarray, centres: np.ndarray, widths: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """z - max z per dimension, z = -0.5·((x - c)/σ)², as :func:`gaussian_memberships` forms it:
    (B, n) -> (B, Σ m_d). A NaN in a dimension's z makes its maximum NaN, as numpy's does."""
    runs, shifted = obs.shape[0], np.empty((obs.shape[0], len(centres)))
    for b in range(runs):
        for d in range(len(starts) - 1):
            top = -np.inf
            for k in range(starts[d], starts[d + 1]):
                t = (obs[b, d] - centres[k]) / widths[k]
                shifted[b, k] = -0.5 * (t * t)
                if not np.isnan(top) and (shifted[b, k] > top or np.isnan(shifted[b, k])):
                    top = shifted[b, k]
            for k in range(starts[d], starts[d + 1]):
                shifted[b, k] = shifted[b, k] - top
    return shifted


@numba.njit(cache=True, error_model="numpy")
def _normalised_products(exponentials: np.ndarray, starts: np.ndarray, n_features: int) -> np.ndarray:
    """Each dimension's memberships over their sum, then every product of one per dimension in
    C order: (B, Σ m_d) -> (B, F)."""
    runs, widest = exponentials.shape[0], np.max(starts[1:] - starts[:-1])
    ones, (stack, left) = np.ones(exponentials.shape[1]), scratch()  # block_dot reads ones[lo : lo + n]
    out, grown, membership = np.empty((runs, n_features)), np.empty(n_features), np.empty(widest)
    for b in range(runs):
        row, size = exponentials[b], 1
        grown[0] = 1.0
        for d in range(len(starts) - 1):
            lo, n = starts[d], starts[d + 1] - starts[d]
            # numpy's sum of the row; a call per dimension costs more than the sum, so one block inline
            total = 0.0 + (block_dot(row, ones, lo, n) if n <= BLOCK else
                           pairwise_dot(row[lo : lo + n], ones[:n], stack, left))
            for j in range(n):
                membership[j] = row[lo + j] / total
            out[b, :size] = grown[:size]
            for i in range(size):
                for j in range(n):
                    grown[i * n + j] = out[b, i] * membership[j]
            size *= n
        out[b] = grown
    return out


def tensor_product(memberships: list[np.ndarray]) -> np.ndarray:
    """Every product of one membership per dimension, C order: [(B, m_d)] -> (B, Π m_d).

    The products are numpy's broadcast ``out[:, :, None] * m[:, None, :]`` dimension by dimension,
    in a compiled loop that forms no intermediate grids: the same numbers to the bit (tested).
    """
    sizes = np.array([m.shape[1] for m in memberships])
    stacked = np.zeros((len(memberships), len(memberships[0]), sizes.max()))
    for d, m in enumerate(memberships):
        stacked[d, :, : sizes[d]] = m
    return _products(stacked, sizes)


@numba.njit(cache=True)
def _products(memberships: np.ndarray, sizes: np.ndarray) -> np.ndarray:
    """The tensor product of memberships (D, B, max m_d), each dimension's first sizes[d] columns."""
    runs = memberships.shape[1]
    out = np.ones((runs, 1))
    for d in range(len(sizes)):
        n, grown = sizes[d], np.empty((runs, out.shape[1] * sizes[d]))
        for b in range(runs):
            for i in range(out.shape[1]):
                for j in range(n):
                    grown[b, i * n + j] = out[b, i] * memberships[d, b, j]
        out = grown
    return out
