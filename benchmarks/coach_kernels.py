"""The compiled loops of a COACH step with its simulated teacher against the numpy they replace.

Both run in this one process on the same arrays, Cart-Pole's shapes at B = 50 (4 × 4 × 4 × 4
grid, 256 features, a credit window of 30 steps), and give the same numbers (tests/test_coach.py,
tests/test_features_and_credit.py and tests/test_teacher.py check them bit for bit); each ratio
is numpy's time over the loop's. Run by hand:

    python benchmarks/coach_kernels.py [--repeats 2000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from study.approximators.rbf import RBFGrid, gaussian_memberships
from study.credit import History
from study.learners.kernels import add_outer, human_model_step
from study.participants.teachers import _attended, cap_alternation

RUNS, WINDOW = 50, 30


def best_time(call, repeats: int) -> float:
    """Seconds per call, the best of three rounds of ``repeats`` calls."""
    call()  # compile, or load the compile cache, before timing
    best = np.inf
    for _ in range(3):
        start = time.perf_counter()
        for _ in range(repeats):
            call()
        best = min(best, (time.perf_counter() - start) / repeats)
    return best


def features_in_numpy(grid: RBFGrid, obs: np.ndarray) -> np.ndarray:
    out = np.ones((len(obs), 1))
    for d, (centres, width) in enumerate(zip(grid.centres, grid.widths)):
        m = gaussian_memberships(obs[:, d], centres, width)
        out = (out[:, :, None] * m[:, None, :]).reshape(len(obs), -1)
    return out


def human_model_in_numpy(v, w, f, h, given, beta, e):
    error = given * (h - (v * f[:, None, :]).sum(axis=-1))
    v = v + (beta * error)[:, :, None] * f[:, None, :]
    rate = np.abs((v * f[:, None, :]).sum(axis=-1)) + 0.5
    return w + (rate * h * e)[:, :, None] * f[:, None, :]


def human_model_compiled(v, w, f, h, given, beta, e):
    rate = np.abs(human_model_step(v, f, h, given, beta)) + 0.5
    add_outer(w, rate * h * e, f)


def caps_in_numpy(h, given, flip, t, last_sign, last_time, now, gap, interval):
    h = h * given[:, None]
    h = np.where(flip[np.arange(len(h)), t], -h, h)
    since = now - last_time + 1e-9
    too_soon = ((h == -last_sign) & (since < gap)) | (since < interval)
    h = np.where(too_soon, 0.0, h)
    return h, np.where(h != 0, h, last_sign), np.where(h != 0, now, last_time)


def caps_compiled(h, given, flip, t, wait, judged, last_sign, last_time, now, gap, interval):
    return cap_alternation(_attended(h, given, flip, t, wait, judged, last_time), last_sign, last_time, now, gap, interval)


def measure(repeats: int, rng: np.random.Generator) -> dict[str, tuple[float, float]]:
    grid = RBFGrid(tuple(np.linspace(-1, 1, 4) for _ in range(4)))
    obs = rng.normal(0, 0.5, (RUNS, 4))
    w, v, f = rng.normal(size=(RUNS, 1, 256)), rng.normal(size=(RUNS, 1, 256)), grid(obs)
    history = History(RUNS, WINDOW, features=(256,))
    for _ in range(WINDOW):
        history.push(features=grid(rng.normal(0, 0.5, (RUNS, 4))))
    credit = rng.random(WINDOW)
    k = np.flatnonzero(credit)
    h, given = rng.choice([-1.0, 1.0], (RUNS, 1)), rng.random((RUNS, 1)) < 0.3
    flip, t = rng.random((RUNS, 100, 1)) < 0.1, rng.integers(0, 100, RUNS)
    last_sign, last_time = rng.choice([-1.0, 1.0], (RUNS, 1)), rng.uniform(0, 1, (RUNS, 1))
    now, gap, interval, wait = np.full((RUNS, 1), 1.0), np.full((RUNS, 1), 0.1), np.full((RUNS, 1), 0.15), np.zeros((RUNS, 1), bool)
    e = np.array([0.5])
    return {
        "features f(s)": (best_time(lambda: features_in_numpy(grid, obs), repeats), best_time(lambda: grid(obs), repeats)),
        "credited f_cred": (best_time(lambda: (credit[k][None, :, None] * history.back("features", k)).sum(axis=1), repeats),
                            best_time(lambda: history.credited("features", credit), repeats)),
        "human model and Δw": (best_time(lambda: human_model_in_numpy(v, w, f, h, given, 0.3, e), repeats),
                               best_time(lambda: human_model_compiled(v.copy(), w.copy(), f, h, given, 0.3, e), repeats)),
        "teacher's attention and caps": (
            best_time(lambda: caps_in_numpy(h, given[:, 0], flip, t, last_sign, last_time, now, gap, interval), repeats),
            best_time(lambda: caps_compiled(h, given[:, 0], flip, t, wait, np.zeros(RUNS), last_sign, last_time, now, gap,
                                            interval), repeats)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=2000, help="calls per timing round")
    args = parser.parse_args()
    print(f"{'part of the step (B = 50)':<30} {'numpy':>9} {'compiled':>9} {'ratio':>6}")
    for name, (numpy_time, compiled) in measure(args.repeats, np.random.default_rng(0)).items():
        print(f"{name:<30} {numpy_time * 1e6:>7.1f}µs {compiled * 1e6:>7.1f}µs {numpy_time / compiled:>6.2f}")
    print("ratio: numpy's time / the compiled loop's; > 1 means the loop is faster.")


if __name__ == "__main__":
    main()
