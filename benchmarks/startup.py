"""Start-up of the ``study`` command: its help, a command's help and a tiny simulation, against
importing the libraries the command used to load before it ran anything.

Each entry is a fresh interpreter started from this one process, the entries taken in turn for
each repeat and the best time of each kept, so the ratios (an entry's time ÷ the reference's)
compare like with like on whatever machine runs it, however loaded. The reference imports
:data:`LIBRARIES`, what every command imported before the commands imported what they run when
they run it; the tiny simulation is ``protocols/example-quick.toml`` at ``--scale quick``, the
simulation's own work included. Run by hand:

    python benchmarks/startup.py [--repeats 5] [--root DIR]

``--root`` measures the ``study`` command of another checkout (an exported older commit, say)
against the same reference.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from study.running.provenance import git_commit

ROOT = Path(__file__).resolve().parents[1]
#: The libraries that ``study --help`` imported until each command imported its own when it ran.
LIBRARIES = ("matplotlib.figure", "scipy.stats", "statsmodels.formula.api", "pandas", "jinja2", "pydantic", "pygame")


def entries(root: Path, out: Path) -> dict[str, list[str]]:
    """Each measured command line, by its label; the simulation writes a new study file in ``out``."""
    study = [sys.executable, "-m", "study.cli"]
    quick = root / "protocols" / "example-quick.toml"
    return {
        "python -c pass": [sys.executable, "-c", "pass"],
        "reference: import the libraries": [sys.executable, "-c", f"import {', '.join(LIBRARIES)}"],
        "study --help": [*study, "--help"],
        "study simulate --help": [*study, "simulate", "--help"],
        "study simulate example-quick, quick": [*study, "simulate", str(quick), "--scale", "quick", "--out", str(out),
                                                "--no-progress"],
    }


def seconds(command: list[str], root: Path) -> float:
    """Wall time of one run of ``command`` in ``root`` (whose ``study`` package it imports), which must succeed."""
    start = time.perf_counter()
    subprocess.run(command, cwd=root, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=5, help="runs of each entry; the best is kept")
    parser.add_argument("--root", type=Path, default=ROOT, help="the checkout whose study command is measured")
    args = parser.parse_args()
    root = args.root.resolve()
    best: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as out:
        for repeat in range(args.repeats):
            for label, command in entries(root, Path(out) / str(repeat)).items():
                best[label] = min(best.get(label, float("inf")), seconds(command, root))
    reference = best["reference: import the libraries"]
    print(f"{root} at commit {git_commit(root)[:12]}, {os.cpu_count()} cores, "
          f"best of {args.repeats}; the reference imports {', '.join(LIBRARIES)}")
    print(f"{'':<38} {'seconds':>8} {'÷ reference':>12}")
    for label, time_s in best.items():
        print(f"{label:<38} {time_s:>8.2f} {time_s / reference:>12.2f}")
    print("ratios < 1 mean faster than importing the libraries alone.")


if __name__ == "__main__":
    main()
