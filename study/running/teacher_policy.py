"""The policy a simulated teacher follows when it was learned before it teaches: chapter 4's
pre-trained P_pt (4.4.1), "a previously trained policy ... used to simulate a human teacher".

A condition's ``teacher.policy`` names a policy-search condition listed before it (validated by
the protocol). Its runs are simulated first and recorded in the same study file, so P_pt is
part of the study's records, resumes with it and is reproduced from its seed. P_pt is the final
mean θ of that condition's best run: the one with the highest mean return over its last
``analysis.final_window`` roll-outs (:func:`best_run`, a rule fixed before any run; the thesis
does not say which run it used). The teacher judges P_pt(s) = θᵀf(s) over the same features as the learner.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from study.protocol.plan import Job
from study.protocol.schema import Protocol
from study.running.assembly import condition_features
from study.store import Store, StoreError


class LinearPolicy:
    """P(s) = θᵀf(s) for a batch of observations; θ of shape (D·F,)."""

    def __init__(self, theta: np.ndarray, features, action_dim: int):
        self.weights = theta.reshape(action_dim, features.n_features)
        self.features = features

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.features(obs) @ self.weights.T


def best_run(episodes: pd.DataFrame, condition_id: str, final_window: int) -> tuple[int, float]:
    """The run P_pt is taken from and its final value: of condition ``condition_id``'s runs, the one
    with the highest mean return over its last ``final_window`` episodes (the first of equals).

    Parameters
    ----------
    episodes : DataFrame
        Long format, with columns condition, run, episode and episode_return
        (:meth:`study.store.Store.episodes`).
    condition_id : str
    final_window : int

    Returns
    -------
    run : int
        Its run index within the condition.
    final : float
        Its mean return over its last ``final_window`` episodes.
    """
    rows = episodes[episodes["condition"] == condition_id].sort_values("episode", kind="stable")
    finals = rows.groupby("run")["episode_return"].apply(lambda r: r.to_numpy()[-final_window:].mean())
    run = int(finals.idxmax())
    return run, float(finals[run])


def teacher_policy(protocol: Protocol, condition_id: str, jobs: list[Job], ids: dict, store: Store) -> LinearPolicy:
    """P_pt: the final policy of the best run of condition ``condition_id``, from the study file.

    Parameters
    ----------
    protocol : Protocol
        At the scale being run.
    condition_id : str
    jobs : list of Job
        The whole plan.
    ids : dict
        Spawn key -> run id in the study file.
    store : Store
    """
    learning = {j.run: j for j in jobs if j.condition == condition_id}
    done = store.episodes_done()
    if any(done.get(ids[j.spawn_key], 0) < j.episodes for j in learning.values()):
        raise StoreError(f"the teacher's policy {condition_id!r} has not finished learning in {store.path}")
    best = learning[best_run(store.episodes(), condition_id, protocol.analysis.final_window)[0]]
    condition = protocol.conditions[best.condition_index]
    task = protocol.task.make()
    theta = store.last_snapshot(ids[best.spawn_key])[0]["learner.mean"]
    return LinearPolicy(theta, condition_features(protocol, condition, task), task.action_dim)
