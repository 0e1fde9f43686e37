"""What the episodic learners of this package share: a batch of linear policies over the task's
features, their first distribution's spread, and acting with a roll-out's parameters.

θ has P = D·F entries, one weight per action dimension and feature, and the policy is
P(s) = θᵀf(s). Every run starts at θ_0 = 0 (the thesis's policies start at action 0), or at the
fit of a demonstration (:meth:`LinearPolicies.imitate`), with
Σ_0 = σ_0² I; the thesis gives no Σ_0, so σ_0 defaults to half of each action dimension's range,
the rule 4.4 gives for COACH's initial e (a platform choice, see the README).
"""

from __future__ import annotations

import numpy as np

from study.approximators.primitives import RIDGE, ridge_regression
from study.interfaces import Exploration


def initial_spread(sigma: tuple[float, ...] | None, action_low: np.ndarray, action_high: np.ndarray,
                   n_features: int) -> np.ndarray:
    """σ_0 per parameter, shape (D·F,): its action dimension's ``sigma``, or half its range if None."""
    half_range = (np.asarray(action_high, dtype=float) - np.asarray(action_low, dtype=float)) / 2
    spread = half_range if sigma is None else np.asarray(sigma, dtype=float)
    if len(spread) != len(half_range):
        raise ValueError(f"sigma needs one value per action dimension ({len(half_range)}), got {sigma}")
    return np.repeat(spread, n_features)


class LinearPolicies:
    """A batch of linear policies, one per run: each run's mean θ_k and its roll-out's parameters.

    Parameters
    ----------
    rollouts : int
        M, the roll-outs per update.
    sigma : tuple of float or None
        σ_0 per action dimension (:func:`initial_spread`).
    features : feature map
        ``n_features`` and ``(B, n) -> (B, F)``: the policy is linear in them.
    action_low, action_high : array, shape (D,)
        The task's action bounds, the unit of σ_0.
    n_runs : int
    """

    def __init__(self, rollouts: int, sigma: tuple[float, ...] | None, features, action_low: np.ndarray,
                 action_high: np.ndarray, n_runs: int):
        self.features = features
        self.rollouts_per_update = rollouts
        self.shape = (len(action_low), features.n_features)
        self.sigma0 = initial_spread(sigma, action_low, action_high, features.n_features)
        self.mean = np.zeros((n_runs, self.sigma0.size))  # θ_0 = 0: every policy starts at action 0
        self.theta = np.zeros((n_runs, self.sigma0.size))  # the parameters of each run's roll-out

    def sample(self, run: int, rng: np.random.Generator, count: int) -> np.ndarray:
        """``count`` samples of the run's N(θ_k, Σ_k) (4.1), shape (count, P)."""
        raise NotImplementedError

    def imitate(self, run: int, obs: np.ndarray, actions: np.ndarray) -> None:
        """Start the run's search at the weights whose policy fits demonstrated actions (N, D)
        at their observations (N, n), by ridge regression (the ProMP's imitation, 5.3); Σ is
        unchanged."""
        self.mean[run] = ridge_regression(self.features(obs), actions[None], RIDGE)[0].ravel()

    def ask(self, run: int, rng: np.random.Generator) -> np.ndarray:
        """The M samples of an update (4.1), shape (M, P)."""
        return self.sample(run, rng, self.rollouts_per_update)

    def exploration(self, run: int, rollout: int) -> Exploration:
        """Pure policy search samples every roll-out of an update at its start (Algorithm 4.2)."""
        return "sampled"

    def current(self, run: int) -> np.ndarray:
        """θ_k, the distribution's mean."""
        return self.mean[run].copy()

    def start_rollout(self, run: int, params: np.ndarray) -> None:
        self.theta[run] = params

    def corrected(self, run: int) -> np.ndarray:
        """The parameters the run's roll-out ended with: no one corrects pure policy search."""
        return self.theta[run].copy()

    def act(self, obs: np.ndarray) -> np.ndarray:
        """P(s) = θᵀf(s) with each run's roll-out parameters; (B, n) -> (B, D)."""
        f = self.features(obs)
        return (self.theta.reshape(len(obs), *self.shape) * f[:, None, :]).sum(axis=-1)
