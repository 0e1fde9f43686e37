"""The compiled linear-learner loops (study.learners.kernels) against the numpy they replace.

Both run in this one process on the same arrays, and give the same numbers (tests/test_sarsa.py
checks them bit for bit); the ratios say how much time the loops save. Shapes are the chapter-3
ones: the bicycle's continuous SARSA(λ) (50 runs × 9 actions × 8,575 features) and Cart-Pole's
(20 runs × 3 actions × 256 features). The update touches one row a run, an episode's first step;
later steps visit a few rows of the A. Run by hand:

    python benchmarks/kernels.py [--repeats 20]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from study.learners.kernels import action_values, traces_and_weights

SHAPES = {"bicycle": (50, 9, 8575), "cartpole": (20, 3, 256)}


def best_time(call, repeats: int) -> float:
    """Seconds per call, the best of three rounds of ``repeats`` calls."""
    best = np.inf
    for _ in range(3):
        start = time.perf_counter()
        for _ in range(repeats):
            call()
        best = min(best, (time.perf_counter() - start) / repeats)
    return best


def numpy_update(w, z, current, f, decay, step):
    """SARSA(λ)'s update over every row, replacing traces, as numpy writes it."""
    z *= decay
    runs = np.arange(len(z))
    z[runs, current] = np.maximum(z[runs, current], f)
    w += step[:, None, None] * z


def measure(shape: tuple[int, int, int], repeats: int, rng: np.random.Generator) -> dict[str, float]:
    runs, actions, features = shape
    w, f = rng.normal(size=shape), rng.dirichlet(np.ones(features), runs)
    z, visited = np.zeros(shape), np.zeros((runs, actions), dtype=bool)
    current, step = rng.integers(actions, size=runs), rng.normal(0, 0.01, runs)
    action_values(w, f)  # compile, or load the compile cache, before timing
    traces_and_weights(w, z, visited, current, f, 0.9, True, step)
    return {"values, numpy": best_time(lambda: (w * f[:, None, :]).sum(axis=-1), repeats),
            "values, compiled": best_time(lambda: action_values(w, f), repeats),
            "update, numpy": best_time(lambda: numpy_update(w, z, current, f, 0.9, step), repeats),
            "update, compiled": best_time(lambda: traces_and_weights(w, z, visited, current, f, 0.9, True, step),
                                          repeats)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=20, help="calls per timing round")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    print(f"{'shape':<22} {'values: numpy':>14} {'compiled':>10} {'ratio':>6} {'update: numpy':>14} {'compiled':>10} "
          f"{'ratio':>6}")
    for name, shape in SHAPES.items():
        t = measure(shape, args.repeats, rng)
        print(f"{name + ' ' + '×'.join(map(str, shape)):<22} {t['values, numpy'] * 1e3:>12.2f}ms "
              f"{t['values, compiled'] * 1e3:>8.2f}ms {t['values, numpy'] / t['values, compiled']:>6.2f} "
              f"{t['update, numpy'] * 1e3:>12.2f}ms {t['update, compiled'] * 1e3:>8.2f}ms "
              f"{t['update, numpy'] / t['update, compiled']:>6.2f}")
    print("ratio: numpy's time / the compiled loop's; > 1 means the loop is faster.")


if __name__ == "__main__":
    main()
