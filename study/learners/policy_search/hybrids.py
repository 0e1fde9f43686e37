"""Policy search guided by corrective feedback: SeqCOACH+PS and SimuCOACH+PS (thesis 4.3).

Both are COACH (:mod:`study.learners.coach`) inside the roll-outs of PI^BB-CMA
(:mod:`study.learners.policy_search.pibb`), the policy search the thesis's hybrids use (4.4.1:
"this faster algorithm is used in the experiments of the hybrid approaches"). They share one
linear policy θ = w over the task's features: a roll-out starts COACH's weights at the roll-out's
θ, the teacher's corrections move them during the roll-out (3.4), and the weights it ends with
are the roll-out's θ′. The step loop runs them as step learners (COACH learns from every
correction) and as episodic ones (the :class:`~study.running.rollouts.RolloutSchedule` chooses
each roll-out's θ by their exploration, and tells PI^BB-CMA the costs).

- **SeqCOACH+PS** (4.3.1, Figure 4.1): COACH alone while the participant advises (the
  condition's ``advised_episodes``, 50 roll-outs in 4.4.1), each roll-out continuing from the
  last; then PI^BB-CMA from the policy COACH left, with Σ_0 = σ_0² I, as pure PS starts.
- **SimuCOACH+PS** (4.3.2, Algorithm 4.3): from the first roll-out on, COACH corrects within
  the roll-outs and PI^BB-CMA updates after every M of them; a corrected roll-out is followed by
  its θ′, an uncorrected one by a sample of N(θ_k, Σ_k), and the update weighs the θ′.

- **PI² guided by COACH** (5.4, Algorithm 5.3): SimuCOACH+PS with PI² for the policy search.
  PI² evaluates every step, so the roll-out keeps, per step, the weights that step acted with,
  [w_m]_t (line 5): a corrected roll-out's change during it enters PI²'s update where it acted.

On a task corrected in a task space other than its actions (the via-point arms with the policy in
the joint space), the COACH inside the roll-outs is Algorithm 5.2's
(:class:`~study.learners.coach.TaskSpaceCoach`), as 5.4 says: "any type of COACH like Algorithms
5.1 or 5.2 is run".

COACH's human model H and its credit carry over from roll-out to roll-out: they model the
teacher, not the policy.
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from annotated_types import Gt, Le
from pydantic.dataclasses import dataclass

from study.interfaces import (
    PARAMETERS,
    Count,
    Exploration,
    Number,
    PerDimension,
    Rollouts,
    Step,
)
from study.learners.coach import Coach, CoachParams
from study.learners.policy_search.pi2 import Pi2, Pi2Params
from study.learners.policy_search.pibb import PibbCma, PibbCmaParams


@dataclass(frozen=True, config=PARAMETERS)
class HybridParams(CoachParams):
    """COACH's parameters (the task's chapter-4 row: β = 0.3, e half the action range, 4.4) and
    PI^BB-CMA's, as a protocol's ``[conditions.params]`` gives them."""

    rollouts: Annotated[Count, Gt(1)] = 10
    """M, the roll-outs per update (4.4: 10)."""
    temperature: Annotated[Number, Gt(0)] = 0.1
    """λ of (4.4), over the costs normalised to [0, 1] (PI^BB-CMA's; dmpbbo's h = 10)."""
    sigma: PerDimension | None = None
    """σ_0 per action dimension, in action units; None: half of each dimension's action range."""

    def search(self) -> PibbCmaParams:
        """The parameters of the policy search."""
        return PibbCmaParams(rollouts=self.rollouts, temperature=self.temperature, sigma=self.sigma)


class CoachInRollouts:
    """COACH correcting the roll-outs of PI^BB-CMA, for a batch of runs; a subclass says how the
    roll-outs are chosen (:meth:`exploration`).

    Parameters
    ----------
    params : HybridParams
    features : RBFGrid
    credit : array, shape (n,)
        COACH's credits for the control period at hand.
    action_low, action_high : array, shape (D,)
    n_runs : int
    coach : Coach, optional
        The COACH that corrects the roll-outs, when not COACH on the actions (Algorithm 5.2's
        :class:`~study.learners.coach.TaskSpaceCoach`).
    """

    def __init__(self, params: HybridParams, features, credit: np.ndarray, action_low: np.ndarray,
                 action_high: np.ndarray, n_runs: int, coach: Coach | None = None):
        self.coach = coach or Coach(params, features, credit, n_runs)
        self.search = self.policy_search(params, features, action_low, action_high, n_runs)
        self.rollouts_per_update = params.rollouts

    def policy_search(self, params: HybridParams, features, action_low: np.ndarray, action_high: np.ndarray,
                      n_runs: int) -> PibbCma:
        """The policy search whose roll-outs COACH corrects: PI^BB-CMA (4.4.1)."""
        return PibbCma(params.search(), features, action_low, action_high, n_runs)

    def start_episode(self, run: int, rng: np.random.Generator) -> None:
        self.coach.start_episode(run, rng)

    def imitate(self, run: int, obs: np.ndarray, actions: np.ndarray) -> None:
        """Start the search's mean, and COACH's weights with it, at the demonstrations' fit."""
        self.search.imitate(run, obs, actions)
        self.coach.imitate(run, obs, actions)

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self.coach.act(obs)

    def learn(self, step: Step) -> None:
        self.coach.learn(step)

    def exploration(self, run: int, rollout: int) -> Exploration:
        raise NotImplementedError

    def ask(self, run: int, rng: np.random.Generator) -> np.ndarray:
        return self.search.ask(run, rng)

    def sample(self, run: int, rng: np.random.Generator, count: int) -> np.ndarray:
        return self.search.sample(run, rng, count)

    def current(self, run: int) -> np.ndarray:
        """θ_k, the policy search's mean."""
        return self.search.current(run)

    def start_rollout(self, run: int, params: np.ndarray) -> None:
        """Start COACH's weights at the roll-out's θ."""
        self.coach.w[run] = params.reshape(self.coach.w.shape[1:])

    def corrected(self, run: int) -> np.ndarray:
        """θ′: COACH's weights, as the teacher's corrections left them."""
        return self.coach.w[run].ravel().copy()

    def tell(self, run: int, rollouts: Rollouts) -> None:
        self.search.tell(run, rollouts)

    def snapshot(self, run: int) -> dict[str, np.ndarray]:
        return ({f"coach.{k}": v for k, v in self.coach.snapshot(run).items()}
                | {f"search.{k}": v for k, v in self.search.snapshot(run).items()})

    def restore(self, run: int, snapshot: dict[str, np.ndarray]) -> None:
        for prefix, part in (("coach.", self.coach), ("search.", self.search)):
            part.restore(run, {k.removeprefix(prefix): v for k, v in snapshot.items() if k.startswith(prefix)})


class SimultaneousCoachSearch(CoachInRollouts):
    """SimuCOACH+PS (Algorithm 4.3): every roll-out is guided."""

    def exploration(self, run: int, rollout: int) -> Exploration:
        return "guided"


class SequentialCoachSearch(CoachInRollouts):
    """SeqCOACH+PS (4.3.1): COACH for the first ``coached_rollouts`` roll-outs, then PI^BB-CMA
    from the policy COACH left.

    Parameters
    ----------
    coached_rollouts : int
        The roll-outs the participant advises (the condition's ``advised_episodes``).
    Others as :class:`CoachInRollouts`.
    """

    def __init__(self, params: HybridParams, features, credit: np.ndarray, action_low: np.ndarray,
                 action_high: np.ndarray, n_runs: int, coached_rollouts: int, coach: Coach | None = None):
        super().__init__(params, features, credit, action_low, action_high, n_runs, coach)
        self.coached_rollouts = coached_rollouts
        self.searching = np.zeros(n_runs, dtype=bool)  # the run's policy search has started

    def exploration(self, run: int, rollout: int) -> Exploration:
        return "coached" if rollout < self.coached_rollouts else "sampled"

    def ask(self, run: int, rng: np.random.Generator) -> np.ndarray:
        """The update's M samples; at the first, the search's mean becomes COACH's policy."""
        if not self.searching[run]:
            self.search.mean[run] = self.corrected(run)
            self.searching[run] = True
        return self.search.ask(run, rng)

    def current(self, run: int) -> np.ndarray:
        """COACH's policy until the search starts, then the search's mean θ_k."""
        return self.search.current(run) if self.searching[run] else self.corrected(run)

    def snapshot(self, run: int) -> dict[str, np.ndarray]:
        return super().snapshot(run) | {"searching": self.searching[run : run + 1].copy()}

    def restore(self, run: int, snapshot: dict[str, np.ndarray]) -> None:
        super().restore(run, snapshot)
        self.searching[run] = snapshot["searching"][0]


@dataclass(frozen=True, config=PARAMETERS)
class GuidedPi2Params(CoachParams):
    """COACH's parameters and PI²'s (:class:`~study.learners.policy_search.pi2.Pi2Params`), as a
    protocol's ``[conditions.params]`` gives them."""

    rollouts: Annotated[Count, Gt(1)] = 10
    """M, the roll-outs per update (chapter 4's 10; chapter 5 gives none)."""
    temperature: Annotated[Number, Gt(0)] = 0.1
    """λ, at every step over the M costs-to-go normalised to [0, 1] (Theodorou's and dmpbbo's h = 10)."""
    sigma: PerDimension | None = None
    """σ_0 per action dimension, in action units; None: half of each dimension's action range."""
    decay: Annotated[Number, Gt(0), Le(1)] = 0.9
    """The factor of the exploration's standard deviation at every update (dmpbbo's 0.9)."""

    def search(self) -> Pi2Params:
        return Pi2Params(rollouts=self.rollouts, temperature=self.temperature, sigma=self.sigma, decay=self.decay)


class GuidedPi2(SimultaneousCoachSearch):
    """PI² guided by COACH (Algorithm 5.3): every roll-out is guided, as SimuCOACH+PS's, and each
    step's weights are kept for PI²'s step-based update (:meth:`step_params`)."""

    step_based = True  # the roll-out loop tells it each step's cost and observation

    def __init__(self, params: GuidedPi2Params, features, credit: np.ndarray, action_low: np.ndarray,
                 action_high: np.ndarray, n_runs: int, max_steps: int, coach: Coach | None = None):
        super().__init__(params, features, credit, action_low, action_high, n_runs, coach)
        self.acted = np.zeros((n_runs, max_steps, self.coach.w[0].size))  # [w_m]_t of the roll-out under way
        self.step = np.zeros(n_runs, dtype=int)

    def policy_search(self, params: GuidedPi2Params, features, action_low: np.ndarray, action_high: np.ndarray,
                      n_runs: int) -> Pi2:
        return Pi2(params.search(), features, action_low, action_high, n_runs)

    def start_episode(self, run: int, rng: np.random.Generator) -> None:
        super().start_episode(run, rng)
        self.step[run] = 0

    def act(self, obs: np.ndarray) -> np.ndarray:
        """P(s) with COACH's weights, which are the weights this step acts with."""
        runs = np.arange(len(obs))
        self.acted[runs, np.minimum(self.step, self.acted.shape[1] - 1)] = self.coach.w.reshape(len(obs), -1)
        self.step += 1
        return super().act(obs)

    def step_params(self, run: int, length: int) -> np.ndarray:
        """[w_m]_t: the weights each of the roll-out's ``length`` steps acted with, shape (T, P)."""
        return self.acted[run, :length].copy()
