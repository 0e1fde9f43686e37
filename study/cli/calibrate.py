"""``study calibrate``: fit the simulated teacher model to the live sessions of a study file."""

from __future__ import annotations

import argparse
import textwrap
from pathlib import Path

from study.calibration.sizes import BOOTSTRAP, MIN_CORRECTIONS, MIN_EPISODES


def add_parser(commands: argparse._SubParsersAction, formatter: type[argparse.HelpFormatter]) -> None:
    """Add ``study calibrate`` to the ``study`` command's subcommands."""
    calibrate = commands.add_parser("calibrate", help="fit teacher models to the live sessions of a study file",
                                    formatter_class=formatter, description=textwrap.dedent(f"""\
        Fit the simulated corrective teacher (study/participants/teachers.py) to each
        participant's live sessions of corrective (COACH-family) conditions. Every step is
        rebuilt by replaying the run from its seeds and key events, and each correction is
        compared with the task's oracle P_T at the steps before it. Fitted, per participant:

          delay         log-normal (median, sigma): the likelihood of the corrections' signs
                        over the pairs they could be about, with mistakes η as the mismatch
          η             mistake_probability: corrections whose sign contradicts P_T there
          refractory    min_interval_s: the 2nd percentile of the gaps between presses of a key
          ε0, decay     feedback_probability, feedback_decay: presses per step out of the
                        refractory window, fitted as ε0·decay^episode
          horizon       anticipation_s: the horizon whose predicted state (the task's internal
                        model, the judged action held) best explains the signs

        Intervals are 95%: a bootstrap over episodes ({BOOTSTRAP} replicates by default), the
        horizon chosen again in each replicate. Times are known to one control period.
        Delay and horizon trade off where the agent's action changes slowly; their difference,
        the lead ([fit] lead_s), is what the signs identify best. The delay shows only where the
        oracle's sign changes within a delay's reach: Cart-Pole episodes that end before a
        person's delay has passed say little about it. A participant needs at least
        {MIN_CORRECTIONS} corrections in {MIN_EPISODES} episodes.

        It writes, in --out (default: <study>.profiles/ beside the study file):
          <participant>.toml  the profile: [teacher] (a protocol's [participants.teacher]),
                              [intervals], [fit]
          population.toml     the spread between participants, one distribution per parameter
          calibration.html    the parameters with intervals, the population, the residuals
        It replaces only files it made itself, and never writes to the study file.

        examples:
          study calibrate studies/example-quick-live.sqlite
          study calibrate studies/example-quick-live.sqlite --participant sub-01 sub-02 --out profiles/"""))
    calibrate.add_argument("study_file", type=Path, metavar="STUDY_DB")
    calibrate.add_argument("--out", type=Path, help="folder of the profiles (default: <study>.profiles/)")
    calibrate.add_argument("--participant", nargs="+", metavar="ID", help="only these participants")
    calibrate.add_argument("--bootstrap", type=int, default=BOOTSTRAP, metavar="N",
                           help=f"bootstrap replicates of the intervals (default {BOOTSTRAP})")
    calibrate.set_defaults(command=run_calibrate_command)


def run_calibrate_command(args: argparse.Namespace) -> int:
    # Imported when the command runs, not to build the parser (see study.cli).
    from reports.calibration import calibration_page
    from study.calibration.calibrate import calibrate, default_out, write_profiles
    from study.calibration.files import write_ours

    if args.bootstrap < 20:
        raise SystemExit("error: --bootstrap needs at least 20 replicates for a 95% interval")
    result = calibrate(args.study_file, args.participant, args.bootstrap)
    for line in result.skipped:
        print(f"not fitted: {line}")
    paths = write_profiles(result, args.out or default_out(args.study_file))
    write_ours(paths["report"], calibration_page(result))
    for fit in result.fits:
        e = fit.estimates
        print(f"{fit.participant}: {fit.corrections} corrections in {fit.episodes} episodes: "
              f"ε0 {e['feedback_probability']:.3g}, "
              f"decay {e['feedback_decay']:.3g}, η {e['mistake_probability']:.3g}, delay median "
              f"{e['delay_median_s']:.3g} s σ {e['delay_sigma']:.3g}, refractory {e['min_interval_s']:.3g} s, "
              f"horizon {e['anticipation_s']:.3g} s -> {paths[fit.participant]}")
    print(f"population: {paths['population']}\nreport: {paths['report']}")
    return 0
