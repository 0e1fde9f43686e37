"""COACH: COrrective Advice Communicated by Humans, for linear models of RBF features (thesis 3.2).

Notation (the thesis's): s the state, f = f(s) its features (shape F), P(s) = wᵀf the policy,
H(s) = vᵀf the model of the human feedback, h in {-1, 0, +1} the correction per action
dimension, e the error magnitude, β the human model's learning rate, c_k the credits.

On a correction, per action dimension with h ≠ 0 (Algorithm 3.2, lines 14-23):

    f_cred = Σ_k c_k f_{t-k}                                                    (3.9)
    v ← v + β (h - vᵀf_cred) f_cred                                              (3.8)
    α = α_max · (|vᵀf_cred| + bias)                                              (3.1), 3.2.3
    w ← w + α · h·e · f_cred                                                     (3.4), (3.6)

α is computed with the updated v, as line 20 follows line 19 (and as in the thesis group's
``linear_RBFs.py``). α_max "multiplies the term of line 19 in Algorithm 3.2" (3.2.3), scaling
the rate to the problem's range; without it α_max = 1. ``alpha_clip`` instead bounds the rate,
α = min(|H| + bias, alpha_clip), as the thesis group's public code does (min(|H| + 0.05, 1) in
COACH-gym's ``linear_RBFs.py``). The ablations of section 3.3.5 replace H:

- ``human_model="none"``: the constant rate α = bias, what (3.1) leaves without H (Algorithm 3.1
  when the credit is ``"none"`` too);
- ``human_model="average"``: H is a running average of past h, H ← H + β (h - H), the same for
  every state.

All arrays carry a leading run axis B, so N simulated participants learn in one batch.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated, Literal

import numpy as np
from annotated_types import Gt
from pydantic.dataclasses import dataclass

from study.approximators.primitives import RIDGE, ridge_regression
from study.approximators.rbf import RBFGrid
from study.credit import Delay, History
from study.interfaces import PARAMETERS, Flag, Number, PerDimension, Step
from study.learners.kernels import add_outer, human_model_step


@dataclass(frozen=True, config=PARAMETERS)
class CoachParams:
    """COACH's parameters, as a protocol's ``[conditions.params]`` gives them; e and β come from
    the task's row (Table 3.1) unless the protocol gives them."""

    e: PerDimension
    """Error magnitude per action dimension, in action units (Table 3.1)."""
    beta: Annotated[Number, Gt(0)]
    """Learning rate β of the human-feedback model H (Table 3.1)."""
    bias: Annotated[Number, Gt(0)] = 0.5
    """The default learning rate, α where |H| = 0 (3.1). The thesis gives no value; see the README."""
    alpha_max: Annotated[Number, Gt(0)] | None = None
    """α_max of 3.2.3: it multiplies the adaptive rate, α = α_max·(|H| + bias); None for 1."""
    alpha_clip: Annotated[Number, Gt(0)] | None = None
    """Optional bound on the adaptive rate, α = min(|H| + bias, alpha_clip), as the thesis group's
    code bounds it (not the thesis's α_max, which scales)."""
    human_model: Literal["state", "none", "average"] = "state"
    """H as the thesis builds it (``state``), or one of the two ablations of section 3.3.5."""
    credit: Literal["teacher"] | Delay = "teacher"
    """Delay density of the credit assigner: ``teacher`` matches the paired simulated teacher's
    delay, or a person's (TAMER's density) in a live session."""
    per_state_step: Flag = False
    """Divide each policy update by ‖f_cred‖²/m, so that a correction moves the action of the
    corrected state by α·h·e, e's meaning in action units (3.4). The corrected state is the
    credit-weighted mean of the steps credited, f_cred/m, m the share of the credit that falls on
    the episode's steps (1 once the episode is longer than the credit window). Normalised
    memberships make ‖f‖² small in many dimensions (about 0.003 on the bicycle's 5-D grid), and
    plain steps tiny."""


class Coach:
    """COACH for a batch of runs (Algorithms 3.1 and 3.2, with multi-dimensional actions, 3.2.4).

    Parameters
    ----------
    params : CoachParams
    features : RBFGrid
    credit : array, shape (n,)
        Credits from :func:`study.credit.credits` for the control period at hand.
    n_runs : int
    action_dim : int, optional
        D, when the corrections are not on the actions (:class:`TaskSpaceCoach`); else one action
        dimension per value of e.
    """

    def __init__(self, params: CoachParams, features: RBFGrid, credit: np.ndarray, n_runs: int,
                 action_dim: int | None = None):
        self.params = params
        self.features = features
        self.credit = credit
        self.e = np.asarray(params.e, dtype=float)
        shape = (n_runs, len(self.e), features.n_features)  # one row of H per channel of h
        self.w = np.zeros((n_runs, action_dim or len(self.e), features.n_features))  # P starts at 0 (3.3)
        self.v = np.zeros(shape)  # human-model weights
        self.h_mean = np.zeros(shape[:2])  # the "average" ablation's H
        self.history = self._history(n_runs)

    def _history(self, n_runs: int) -> History:
        """What credit needs of past steps: their features."""
        return History(n_runs, len(self.credit), features=(self.features.n_features,))

    def act(self, obs: np.ndarray) -> np.ndarray:
        """P(s) for a batch of observations, shape (B, n) -> (B, D); remembers f(s) for credit."""
        f = self.features(obs)
        self._remember(obs, f)
        return (self.w * f[:, None, :]).sum(axis=-1)

    def _remember(self, obs: np.ndarray, f: np.ndarray) -> None:
        self.history.push(features=f)

    def learn(self, step: Step) -> None:
        """Apply the corrections h = ``step.signal`` (shape (B, channels), entries in {-1, 0, 1})."""
        h = step.signal
        given = h != 0
        if not given.any():
            return
        f = self.history.credited("features", self.credit)  # f_cred (3.9)
        rate = self._update_human_model(h, given, f)
        add_outer(self.w, self._scale(rate, h, f), f)

    def _scale(self, rate: np.ndarray, h: np.ndarray, f: np.ndarray) -> np.ndarray:
        """Δw = scale ⊗ f_cred with scale = α·h·e (3.4), the per-state step's over ‖f_cred‖²/m;
        rate and h (B, D), f_cred (B, F)."""
        if self.params.per_state_step:
            rate = rate * self._per_state(f)
        return rate * h * self.e

    def _per_state(self, f: np.ndarray) -> np.ndarray:
        """m/‖f_cred‖², shape (B, 1): the per-state step's factor (``per_state_step``)."""
        share = self.history.credit_in_episode(self.credit)[:, None]
        return share / np.maximum((f * f).sum(axis=-1, keepdims=True), np.finfo(float).tiny)

    def _update_human_model(self, h: np.ndarray, given: np.ndarray, f: np.ndarray) -> np.ndarray:
        """Update H where a correction was given (3.8) and return the rate α per dimension (3.1)."""
        p = self.params
        if p.human_model == "none":
            return np.full(h.shape, p.bias)
        if p.human_model == "average":
            self.h_mean += given * p.beta * (h - self.h_mean)
            prediction = self.h_mean
        else:
            prediction = human_model_step(self.v, f, np.asarray(h, dtype=float), given, float(p.beta))
        rate = np.abs(prediction) + p.bias
        if p.alpha_max is not None:
            rate = p.alpha_max * rate
        return rate if p.alpha_clip is None else np.minimum(rate, p.alpha_clip)

    def imitate(self, run: int, obs: np.ndarray, actions: np.ndarray) -> None:
        """Start the run's policy from demonstrations: the weights whose P(s) fits the
        demonstrated actions (N, D) at their observations (N, n) best, by ridge regression with
        :data:`~study.approximators.primitives.RIDGE` (the ProMP's imitation, 5.3, when the
        features are a basis of the phase)."""
        self.w[run] = ridge_regression(self.features(obs), actions[None], RIDGE)[0]

    def start_episode(self, run: int, rng: np.random.Generator) -> None:
        """Forget the previous episode's features: credit never crosses an episode boundary.
        COACH draws nothing: its exploration is the teacher's."""
        self.history.start_episode(run)

    def snapshot(self, run: int) -> dict[str, np.ndarray]:
        """The run's learned state, enough to continue exactly where it stopped."""
        return {"w": self.w[run].copy(), "v": self.v[run].copy(), "h_mean": self.h_mean[run].copy()}

    def restore(self, run: int, snapshot: dict[str, np.ndarray]) -> None:
        self.w[run], self.v[run], self.h_mean[run] = snapshot["w"], snapshot["v"], snapshot["h_mean"]


class TaskSpaceCoach(Coach):
    """COACH for a policy in the joint space corrected in the task space (Algorithm 5.2).

    h is one sign per task-space axis, and so are e, β's model H and the rate α(z); the policy is
    over the task's actions. A correction's error in the task space, error_X = h·e·α(z) (5.5,
    line 21), becomes the actions' error through the task's kinematics (lines 22-24,
    :meth:`tasks.base.TaskSpaceTask.action_error`) at the credited observation, the observations
    of the steps the delay may have meant weighted as their features are (line 17: the expected
    joints under the delay's density), and Δw = error_q·Φ^cred (line 25).

    Parameters
    ----------
    action_error : callable
        The task's ``action_error(obs (B, n), error (B, K)) -> (B, D)``.
    obs_dim : int
    Others as :class:`Coach`, ``action_dim`` required.
    """

    def __init__(self, params: CoachParams, features: RBFGrid, credit: np.ndarray, n_runs: int, action_dim: int,
                 action_error: Callable[[np.ndarray, np.ndarray], np.ndarray], obs_dim: int):
        self.obs_dim = obs_dim
        self.action_error = action_error
        super().__init__(params, features, credit, n_runs, action_dim)

    def _history(self, n_runs: int) -> History:
        """Features and observations: the credited observation is where the correction is mapped."""
        return History(n_runs, len(self.credit), features=(self.features.n_features,), obs=(self.obs_dim,))

    def _remember(self, obs: np.ndarray, f: np.ndarray) -> None:
        self.history.push(features=f, obs=obs)

    def _scale(self, rate: np.ndarray, h: np.ndarray, f: np.ndarray) -> np.ndarray:
        """Δw = error_q ⊗ Φ^cred, error_q the task's map of error_X = h·e·α (B, K) at the credited
        observation; the per-state step divides the actions' error, not error_X, by ‖f_cred‖²/m, so
        that error_X is how far the correction moves the effector at the corrected moment."""
        share = self.history.credit_in_episode(self.credit)[:, None]  # the credit's weight on the episode
        obs = self.history.credited("obs", self.credit) / np.maximum(share * self.credit.sum(), np.finfo(float).tiny)
        error = self.action_error(obs, rate * h * self.e)
        if self.params.per_state_step:
            error = error * self._per_state(f)
        return error
