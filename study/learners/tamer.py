"""TAMER: Training an Agent Manually via Evaluative Reinforcement (Knox & Stone 2009), with credit.

Notation: f = f(s) the state's features (shape F), a one of the task's A discrete actions
(``task.discrete_actions``), h in {-1, 0, +1} the participant's reward for what they saw,
φ(s, a) the state-action features: f(s) in a's block of an A·F vector and zeros elsewhere, so
that the model of the human reward is linear, one weight vector per action,

    Ĥ(s, a) = wᵀφ(s, a) = w_aᵀ f(s).

The agent acts greedily on Ĥ: a = argmax_a Ĥ(s, a). TAMER models the participant's immediate
reward and does not look ahead (no discount, no bootstrap).

On a reward h ≠ 0, TAMER's credit assigner spreads it over the steps the participant may have
been reacting to, with the credits c_k of the step k back (``study.credit``, 3.2; the thesis's
COACH uses "exactly" this assigner, 3.2.2), and takes one gradient step on the squared error of
the credited prediction (Knox & Stone, "Interactively shaping agents via human reinforcement:
the TAMER framework", K-CAP 2009, the credit-assigned update of TAMER with a linear model)::

    φ_cred = Σ_k c_k φ(s_{t-k}, a_{t-k})       each step's features in the block of its action
    δ = h - wᵀφ_cred
    w ← w + α δ φ_cred

so every action block is moved by the credited features of the steps that took that action.
Steps of an earlier episode get no credit. With ``credit = "none"`` (c_0 = 1) it is the plain
update w_a ← w_a + α (h - Ĥ(s, a)) f(s) on the step just executed.

**Ties and the initial policy**: Ĥ = 0 everywhere at first. Among actions of equal Ĥ the choice
is the one closest to 0, then the lowest index (:func:`study.learners.discrete.tie_order`), so the
untrained agent does a = 0 where the action set holds 0, as the thesis's policies start (3.3).

**Step size**: Table 3.1 gives TAMER the SARSA(λ) learning rates ("The same learning rates of
SARSA(λ) were used for TAMER and ACTAMER", 3.3). The RBF features sum to 1, so α is used as
given, as SARSA uses it.

TAMER draws no random numbers: it explores only as the participant's rewards steer it.
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from annotated_types import Gt
from pydantic.dataclasses import dataclass

from study.credit import Delay, History
from study.interfaces import PARAMETERS, Number, Step
from study.learners.discrete import greedy, tie_order
from study.learners.kernels import action_values


@dataclass(frozen=True, config=PARAMETERS)
class TamerParams:
    """TAMER's parameters, as a protocol's ``[conditions.params]`` gives them."""

    alpha: Annotated[Number, Gt(0)]
    """Learning rate α of Ĥ (Table 3.1: the task's SARSA(λ) α_s, unless the protocol gives one)."""
    credit: Literal["teacher"] | Delay = "teacher"
    """Delay density of the credit assigner: ``teacher`` matches the paired teacher's delay."""


def credited_state_actions(history: History, credit: np.ndarray, n_actions: int) -> np.ndarray:
    """φ_cred = Σ_k c_k φ(s_{t-k}, a_{t-k}) over the past features and action indices.

    Parameters
    ----------
    history : History
        Each step's ``features`` f(s), shape (F,), and ``action`` index; a run's earlier
        episodes are forgotten.
    credit : array, shape (n,)
        c_k for k = 0 … n-1 steps back.
    n_actions : int

    Returns
    -------
    array, shape (B, A, F)
        Row a holds Σ over the credited steps that took action a of c_k f_{t-k}.
    """
    back = np.flatnonzero(credit)
    past, taken = history.back("features", back), history.back("action", back)  # (B, k, F), (B, k)
    # One action block at a time keeps memory at (B, k, F), as for COACH's f_cred.
    blocks = [((credit[back] * (taken == a))[:, :, None] * past).sum(axis=1) for a in range(n_actions)]
    return np.stack(blocks, axis=1)


def tamer_update(w: np.ndarray, phi: np.ndarray, h: np.ndarray, alpha: float) -> np.ndarray:
    """w ← w + α (h - wᵀφ) φ where h ≠ 0; w and φ (B, A, F), h (B,). Returns the new w."""
    error = (h != 0) * (h - (w * phi).sum(axis=(1, 2)))
    return w + alpha * error[:, None, None] * phi


class Tamer:
    """TAMER for a batch of runs, greedy over a discrete action set.

    Parameters
    ----------
    params : TamerParams
    features : feature map
        ``n_features`` and ``(B, n) -> (B, F)``, e.g. :class:`study.approximators.rbf.RBFGrid`.
    credit : array, shape (n,)
        Credits from :func:`study.credit.credits` for the control period at hand.
    actions : array, shape (A, D)
        The discrete actions, in the task's action units (``task.discrete_actions``).
    n_runs : int
    """

    def __init__(self, params: TamerParams, features, credit: np.ndarray, actions: np.ndarray, n_runs: int):
        self.params = params
        self.features = features
        self.credit = np.asarray(credit, dtype=float)
        self.actions = np.asarray(actions, dtype=float)
        self.order = tie_order(self.actions)
        self.w = np.zeros((n_runs, len(self.actions), features.n_features))
        self.history = History(n_runs, len(self.credit), features=(features.n_features,), action=((), int))

    def act(self, obs: np.ndarray) -> np.ndarray:
        """argmax_a Ĥ(s, a) for observations (B, n) -> actions (B, D); remembers f(s) and a."""
        f = self.features(obs)
        a = greedy(action_values(self.w, f), self.order)
        self.history.push(features=f, action=a)
        return self.actions[a]

    def learn(self, step: Step) -> None:
        """Apply the human rewards h = ``step.signal`` (shape (B,), entries in {-1, 0, 1})."""
        h = np.asarray(step.signal, dtype=float)
        if not h.any():
            return
        phi = credited_state_actions(self.history, self.credit, len(self.actions))
        self.w = tamer_update(self.w, phi, h, self.params.alpha)

    def start_episode(self, run: int, rng: np.random.Generator) -> None:
        """Forget the previous episode's steps: credit never crosses an episode boundary."""
        self.history.start_episode(run)

    def snapshot(self, run: int) -> dict[str, np.ndarray]:
        """The run's Ĥ weights, enough to continue exactly where it stopped."""
        return {"w": self.w[run].copy()}

    def restore(self, run: int, snapshot: dict[str, np.ndarray]) -> None:
        self.w[run] = snapshot["w"]
