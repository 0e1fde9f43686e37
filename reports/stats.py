"""Statistics over the long episode table (one row per episode, as :meth:`Store.episodes` gives).

Every function takes a DataFrame and column names and returns a DataFrame with documented
columns. Episodes are numbered from 1 in everything shown; the store counts from 0.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

RUN = ["participant", "run"]


def runs_by_episode(df: pd.DataFrame, value: str = "episode_return") -> pd.DataFrame:
    """One condition's runs as rows (participant, run) and episodes as columns."""
    return df.pivot_table(index=RUN, columns="episode", values=value)


def run_matrix(df: pd.DataFrame, value: str = "episode_return") -> np.ndarray:
    """One condition's runs as a (runs, episodes) array; every run must have the same episodes."""
    return runs_by_episode(df, value).to_numpy()


def bootstrap_means(matrix: np.ndarray, n_boot: int, rng: np.random.Generator) -> np.ndarray:
    """Means over runs of ``n_boot`` resamples of the runs (rows); shape (n_boot, episodes)."""
    idx = rng.integers(0, len(matrix), size=(n_boot, len(matrix)))
    return matrix[idx].mean(axis=1)


def learning_curves(df: pd.DataFrame, value: str = "episode_return", by: str = "condition",
                    n_boot: int = 2000, seed: int = 0, confidence: float = 0.95) -> pd.DataFrame:
    """Mean per episode with a percentile bootstrap interval over runs.

    Returns
    -------
    DataFrame with columns ``by``, episode (from 1), mean, low, high, runs.
    """
    rng = np.random.default_rng(seed)
    tail = (1 - confidence) / 2 * 100
    parts = []
    for name, group in df.groupby(by, sort=False):
        matrix = run_matrix(group, value)
        boot = bootstrap_means(matrix, n_boot, rng)
        parts.append(pd.DataFrame({
            by: name, "episode": np.arange(1, matrix.shape[1] + 1), "mean": matrix.mean(axis=0),
            "low": np.percentile(boot, tail, axis=0), "high": np.percentile(boot, 100 - tail, axis=0),
            "runs": len(matrix)}))
    return pd.concat(parts, ignore_index=True)


def first_reaching(curve: np.ndarray, level: np.ndarray | float) -> np.ndarray:
    """First episode (from 1) at which each curve (last axis) reaches ``level``; NaN if never."""
    reached = np.asarray(curve) >= np.expand_dims(np.asarray(level), -1)
    return np.where(reached.any(axis=-1), reached.argmax(axis=-1) + 1.0, np.nan)


def criterion_level(final: np.ndarray | float, criterion: float, baseline: float) -> np.ndarray | float:
    """The return that counts as reaching ``criterion`` of the final performance.

    Performance is measured from ``baseline``, the return of an agent that learned nothing (0 for
    Cart-Pole, so 95% of a final 5,000 steps is 4,750, as in 3.3.5; -1,000 for Mountain Car,
    whose returns are negative).
    """
    return baseline + criterion * (final - baseline)


def criterion_episodes(mean_curve: np.ndarray, criterion: float, final_window: int, baseline: float) -> np.ndarray:
    """Episodes for a mean curve (…, episodes) to reach the criterion of its final value, the mean
    of its last ``final_window`` episodes (3.3.5: "95% of the final performance")."""
    final = mean_curve[..., -final_window:].mean(axis=-1)
    return first_reaching(mean_curve, criterion_level(final, criterion, baseline))


def episodes_to_criterion(df: pd.DataFrame, criterion: float, final_window: int, baseline: float = 0.0,
                          value: str = "episode_return", by: str = "condition") -> pd.DataFrame:
    """Per run: the first episode at the criterion of its condition's final mean return.

    Runs that never get there are right-censored at their last episode, not dropped.

    Returns
    -------
    DataFrame with columns ``by``, participant, run, episode, censored.
    """
    rows = []
    for name, group in df.groupby(by, sort=False):
        wide = runs_by_episode(group, value)
        matrix = wide.to_numpy()
        level = criterion_level(matrix.mean(axis=0)[-final_window:].mean(), criterion, baseline)
        reached = first_reaching(matrix, level)
        for (participant, run), episode in zip(wide.index, reached):
            censored = bool(np.isnan(episode))
            rows.append({by: name, "participant": participant, "run": run,
                         "episode": matrix.shape[1] if censored else episode, "censored": censored})
    return pd.DataFrame(rows)


def criterion_summary(df: pd.DataFrame, criterion: float, final_window: int, reference: str | None,
                      baseline: float = 0.0, value: str = "episode_return", by: str = "condition",
                      n_boot: int = 2000, seed: int = 0) -> pd.DataFrame:
    """Per condition: final value, episodes to criterion (mean curve and Kaplan-Meier median over
    runs), censored runs, and the ratio to ``reference`` with a 95% bootstrap interval.

    The ratio resamples runs within each condition and recomputes both mean curves; a resample in
    which either never reaches its criterion is left out of the interval.
    """
    rng = np.random.default_rng(seed)
    per_run = episodes_to_criterion(df, criterion, final_window, baseline, value, by)
    matrices = {name: run_matrix(g, value) for name, g in df.groupby(by, sort=False)}
    boots = {name: criterion_episodes(bootstrap_means(m, n_boot, rng), criterion, final_window, baseline)
             for name, m in matrices.items()}
    rows = []
    for name, matrix in matrices.items():
        runs = per_run[per_run[by] == name]
        mean_curve = matrix.mean(axis=0)
        row = {by: name, "final": mean_curve[-final_window:].mean(),
               "episodes": criterion_episodes(mean_curve, criterion, final_window, baseline).item(),
               "km_median": _km_median(runs), "runs": len(runs), "censored": int(runs["censored"].sum())}
        if reference is not None:
            ratio = boots[name] / boots[reference]
            ratio = ratio[np.isfinite(ratio)]
            ref_episodes = criterion_episodes(matrices[reference].mean(axis=0), criterion, final_window, baseline).item()
            row |= {"ratio": row["episodes"] / ref_episodes,
                    "ratio_low": np.percentile(ratio, 2.5) if len(ratio) else np.nan,
                    "ratio_high": np.percentile(ratio, 97.5) if len(ratio) else np.nan}
        rows.append(row)
    return pd.DataFrame(rows)


def _km_median(runs: pd.DataFrame) -> float:
    """Kaplan-Meier median episodes to criterion of ``runs`` (:func:`episodes_to_criterion`'s rows);
    NaN when half the runs never reach it."""
    # Imported here: statsmodels loads much of scipy, and the claims' metrics, which ``study
    # simulate`` and ``study validate`` use, need this module but no survival function.
    from statsmodels.duration.survfunc import SurvfuncRight

    survival = SurvfuncRight(runs["episode"].to_numpy(float), (~runs["censored"]).to_numpy(int))
    below = survival.surv_times[survival.surv_prob <= 0.5]
    return float(below[0]) if len(below) else np.nan


def relative_difference(curves: pd.DataFrame, reference: str, scale: float, by: str = "condition") -> pd.DataFrame:
    """Per episode, (mean return - reference's mean return) / scale, in percent (Figure 3.13).

    Returns
    -------
    DataFrame with columns ``by``, episode, difference.
    """
    wide = curves.pivot(index="episode", columns=by, values="mean")
    diff = wide.sub(wide[reference], axis=0).div(scale).mul(100).drop(columns=reference)
    return diff.reset_index().melt(id_vars="episode", var_name=by, value_name="difference")


def scenario_summary(metrics: pd.DataFrame, scenarios: int, finished: str | None) -> pd.DataFrame:
    """Per evaluation measure, scenario and condition: the mean and standard error over finished
    episodes, and how many of the episodes finished.

    Scenarios cycle through the evaluation episodes (episode e is scenario e mod ``scenarios`` + 1).
    ``finished`` names the measure that is 1 when an episode ended before its time limit; the
    others are measured on those episodes only (a time-capped episode's dribbling time is
    censored, not a time). Without it every episode counts.

    Returns
    -------
    DataFrame with columns measure, scenario, condition, mean, sem, finished, episodes.
    """
    metrics = metrics.assign(scenario=metrics["episode"] % scenarios + 1)
    key = ["participant", "condition", "stage", "run", "episode"]
    if finished is not None:
        done = metrics[metrics["name"] == finished].set_index(key)["value"] == 1
        metrics = metrics.assign(done=done.reindex(pd.MultiIndex.from_frame(metrics[key])).to_numpy())
    else:
        metrics = metrics.assign(done=True)
    counts = metrics.groupby(["name", "scenario", "condition"]).agg(finished=("done", "sum"), episodes=("done", "size"))
    shown = metrics[metrics["done"] | (metrics["name"] == finished)]
    values = shown.groupby(["name", "scenario", "condition"])["value"].agg(["mean", "sem"])
    out = counts.join(values).reset_index().rename(columns={"name": "measure"})
    return out[["measure", "scenario", "condition", "mean", "sem", "finished", "episodes"]]
