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

import numba
import numpy as np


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

    @property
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
        """
        return tensor_product([gaussian_memberships(obs[:, d], c, w)
                               for d, (c, w) in enumerate(zip(self.centres, self.widths))])


def gaussian_memberships(x: np.ndarray, centres: np.ndarray, width: float | np.ndarray) -> np.ndarray:
    """exp(-(x - c)² / 2σ²) per centre, normalised: shape (B,) -> (B, m), rows summing to 1.

    σ is one width for every centre, or one per centre (shape (m,)).
    """
    z = -0.5 * ((x[:, None] - centres) / width) ** 2
    # Shifting by the row maximum keeps far-away states from underflowing to 0/0.
    m = np.exp(z - z.max(axis=1, keepdims=True))
    return m / m.sum(axis=1, keepdims=True)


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
