"""Greedy and ε-greedy choice over a task's discrete action set, shared by SARSA(λ) and TAMER.

Action values are linear in the features, one weight vector per action: Q(s, a) = w_aᵀf. Ties
go to the action closest to 0, then to the lowest index, so an untrained agent (all values
equal) does a = 0 where the action set holds 0, as the thesis's policies start (3.3).
"""

from __future__ import annotations

import numpy as np


def tie_order(actions: np.ndarray) -> np.ndarray:
    """Action indices by preference among equal values: closest to 0 first, then lowest index.

    >>> tie_order(np.array([[-1.0], [0.0], [1.0]]))
    array([1, 0, 2])
    """
    return np.argsort(np.linalg.norm(actions, axis=1), kind="stable")


def greedy(q: np.ndarray, order: np.ndarray) -> np.ndarray:
    """argmax_a q, ties broken by ``order`` (see :func:`tie_order`); q (B, A) -> (B,) indices."""
    return order[np.argmax(q[:, order], axis=1)]


def epsilon_greedy(q: np.ndarray, order: np.ndarray, epsilon: float, u: np.ndarray,
                   random_action: np.ndarray) -> np.ndarray:
    """The greedy action, or ``random_action`` where the uniform ``u`` < ε; shapes (B,)."""
    return np.where(u < epsilon, random_action, greedy(q, order))
