"""SARSA(λ): the autonomous reinforcement learner of chapter 3 (Table 3.1), over a discrete action set.

Notation: f = f(s) the state's features (shape F), a one of the task's A discrete actions
(``task.discrete_actions``), Q(s, a) = w_aᵀf with one weight vector per action, r the task's
reward, γ the discount, λ the trace decay, z the eligibility traces (one per weight), ε the
exploration probability.

Each step, with a' chosen ε-greedily in s' (Sutton & Barto 2018, section 12.7, Sarsa(λ) with
linear function approximation, and its boxed algorithm for binary features)::

    δ = r + γ Q(s', a') (1 - terminal) - Q(s, a)       no bootstrap beyond a terminal state
    z ← γλ z,  then  z_a ← z_a + f       (accumulating: ∇_w Q(s, a) = f in a's block)
               or    z_a ← max(z_a, f)   (replacing)
    w ← w + α δ z

Both Q values are taken before the update. Traces are cleared when an episode starts.

**Replacing traces** are defined by Sutton & Barto for binary features (z_i ← 1 where the feature
is active, the box of 12.7); max(z_a, f) is that rule for any features in [0, 1], and exactly it for the
one-hot features of :class:`study.approximators.boxes.Boxes`. Traces of the other actions in the same state
are not cleared (Singh & Sutton's 1996 option; Sutton & Barto's box does not clear them).
Replacing is the default because Randløv & Alstrøm (1998), whose tabular bicycle agent the thesis
follows, used replacing traces.

**Step size**: α is used as given. Sutton & Barto divide α by the number of active features
(α/m for m tilings) so that one update moves Q(s, a) by about αδ; the RBF features of
:mod:`study.approximators.rbf` sum to 1 and the one-hot boxes have one active feature, so no division is
needed: with fresh traces one update moves Q(s, a) by αδ·|f|², and |f|² ≤ (Σ f)² = 1.

**Linear and tabular**: the same class over RBF features (``study.approximators.rbf.RBFGrid``, "continuous
SARSA(λ)") or over boxes (``study.approximators.boxes.Boxes``, "tabular SARSA(λ)", 3.3.4).

**Ties and the initial policy**: Q = 0 everywhere at first (the thesis's policies start at
action 0, 3.3). Among actions of equal Q the greedy choice is the one closest to 0 (smallest
Euclidean norm), then the lowest index, so the untrained greedy policy is a = 0 where the action
set holds 0 (Mountain Car, Cart-Pole, the bicycle) and the smallest action otherwise (dribbling's
10 mm/s).

**Randomness**: ε-greedy draws a uniform and a random action index per choice. One episode has at
most ``max_steps`` steps and ``max_steps + 1`` choices (the first action, then a' after every
step, also after the last, where a truncated episode still bootstraps), so
:meth:`Sarsa.start_episode` draws ``max_steps + 1`` of each from the run's generator.
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from annotated_types import Ge, Gt, Le
from pydantic.dataclasses import dataclass

from study.interfaces import PARAMETERS, Number, Step
from study.learners.discrete import epsilon_greedy, tie_order
from study.learners.kernels import action_values, traces_and_weights

Unit = Annotated[Number, Ge(0), Le(1)]


@dataclass(frozen=True, config=PARAMETERS)
class SarsaParams:
    """SARSA(λ)'s parameters, as a protocol's ``[conditions.params]`` gives them; λ, α, ε and γ
    come from the task's row (Table 3.1) unless the protocol gives them."""

    trace_decay: Unit
    """λ, the decay of the eligibility traces (Table 3.1)."""
    alpha: Annotated[Number, Gt(0)]
    """Step size α_s (Table 3.1), not divided by anything (see the module notes)."""
    epsilon: Unit
    """Probability ε of a uniformly random action (Table 3.1)."""
    gamma: Unit
    """Discount factor γ (Table 3.1)."""
    traces: Literal["replacing", "accumulating"] = "replacing"
    """How a visit marks the traces: z_a ← max(z_a, f) or z_a ← z_a + f."""
    initial_value: Number = 0.0
    """Q of every state and action before learning. Features that sum to 1 (RBF rows, one-hot
    boxes) make it exact. Ties still give a = 0, so the policy starts at 0 (3.3) either way; a
    value above the returns to come is Sutton & Barto's optimistic start (2.6), which makes the
    untried actions worth trying when every step is rewarded."""


def td_error(reward: np.ndarray, q_sa: np.ndarray, q_next: np.ndarray, gamma: float,
             terminal: np.ndarray) -> np.ndarray:
    """δ = r + γ Q(s', a') (1 - terminal) - Q(s, a); all shapes (B,)."""
    return reward + gamma * np.where(terminal, 0.0, q_next) - q_sa


class Sarsa:
    """SARSA(λ) for a batch of runs, ε-greedy over a discrete action set.

    Parameters
    ----------
    params : SarsaParams
    features : feature map
        ``n_features`` and ``(B, n) -> (B, F)``: an RBF grid (linear SARSA) or
        :class:`study.approximators.boxes.Boxes` (tabular SARSA).
    actions : array, shape (A, D)
        The discrete actions, in the task's action units (``task.discrete_actions``).
    n_runs : int
    max_steps : int
        The task's episode limit, which sizes each episode's block of random numbers.

    Notes
    -----
    ``act`` returns the action chosen in the previous ``learn`` (a' of the previous step); at an
    episode's first step, it chooses ε-greedily. ``learn`` chooses a' in ``step.next_obs`` and
    keeps it for the next ``act``, except for runs whose episode ended.
    """

    def __init__(self, params: SarsaParams, features, actions: np.ndarray, n_runs: int, max_steps: int):
        self.params = params
        self.features = features
        self.actions = np.asarray(actions, dtype=float)
        self.order = tie_order(self.actions)
        shape = (n_runs, len(self.actions), features.n_features)
        self.w = np.full(shape, params.initial_value)  # Q equal everywhere: the greedy policy starts at a = 0
        self.z = np.zeros(shape)
        self.visited = np.zeros(shape[:2], dtype=bool)  # (run, action) rows with a trace this episode
        self.f = np.zeros((n_runs, features.n_features))  # features of the state acted in
        self.current = np.zeros(n_runs, dtype=int)  # index of the action being executed
        self.pending = np.full(n_runs, -1)  # a' chosen by learn; -1 where an episode starts
        self.u = np.ones((n_runs, max_steps + 1))
        self.random_action = np.zeros((n_runs, max_steps + 1), dtype=int)
        self.draws = np.zeros(n_runs, dtype=int)  # choices made so far in the episode

    def _choose(self, q: np.ndarray, where: np.ndarray) -> np.ndarray:
        """ε-greedy choices from Q values (B, A), using up one draw of the runs ``where``."""
        runs = np.arange(len(q))
        u, random_action = self.u[runs, self.draws], self.random_action[runs, self.draws]
        self.draws += where
        return epsilon_greedy(q, self.order, self.params.epsilon, u, random_action)

    def act(self, obs: np.ndarray) -> np.ndarray:
        """The actions (B, D) for observations (B, n)."""
        self.f = self.features(obs)
        fresh = self.pending < 0
        if fresh.any():
            chosen = self._choose(action_values(self.w, self.f), fresh)
            self.pending = np.where(fresh, chosen, self.pending)
        self.current, self.pending = self.pending, np.full(len(obs), -1)
        return self.actions[self.current]

    def learn(self, step: Step) -> None:
        """Update from the step just executed with the task's reward (``step.signal`` is None)."""
        p = self.params
        runs = np.arange(len(self.w))
        f_next = self.features(step.next_obs)
        q_sa = action_values(self.w, self.f)[runs, self.current]
        q_next_all = action_values(self.w, f_next)
        chosen = self._choose(q_next_all, np.ones(len(runs), dtype=bool))
        delta = td_error(step.reward, q_sa, q_next_all[runs, chosen], p.gamma, step.terminal)
        traces_and_weights(self.w, self.z, self.visited, self.current, self.f, p.gamma * p.trace_decay,
                           p.traces == "replacing", p.alpha * delta)
        self.pending = np.where(step.ended, -1, chosen)

    def start_episode(self, run: int, rng: np.random.Generator) -> None:
        """Clear the run's traces and draw its episode's ε-greedy uniforms and random actions."""
        n = self.u.shape[1]
        self.u[run] = rng.random(n)
        self.random_action[run] = rng.integers(len(self.actions), size=n)
        self.draws[run] = 0
        self.z[run] = 0.0
        self.visited[run] = False
        self.pending[run] = -1

    def snapshot(self, run: int) -> dict[str, np.ndarray]:
        """The run's Q weights: at an episode end nothing else carries over."""
        return {"w": self.w[run].copy()}

    def restore(self, run: int, snapshot: dict[str, np.ndarray]) -> None:
        self.w[run] = snapshot["w"]
