"""The ``study`` command: one module per subcommand, each adding its parser (``add_parser``).

A command's module imports what the command runs in the function that runs it, so that building
the parser (``study --help``) loads no numerical library, and each command only the libraries it
uses: ``study simulate`` draws no figure, and never imports matplotlib.
"""

from __future__ import annotations

import argparse
import shlex
import sys

from reports.experiments import EXPERIMENTS
from study.cli import (
    calibrate,
    compare,
    demo,
    export,
    participants,
    power,
    replay,
    report,
    reproduce,
    session,
    simulate,
    validate,
)
from study.errors import StudyError

DESCRIPTION = """\
coach-study runs user studies of interactive machine learning (the COACH thesis's studies and
studies like them) from protocol files, with simulated participants, and rebuilds their reports.

A typical session:
  study validate protocols/ch3-ablation-cartpole.toml     check a protocol before running it
  study simulate protocols/ch3-ablation-cartpole.toml     run it with simulated participants
  study report studies/ch3-ablation-cartpole.sqlite       build its HTML report
  study export studies/ch3-ablation-cartpole.sqlite --bids bids/ch3
                                                          write it as a BIDS tree
  study participants add sub-01 --age 27 --occupation student --group A
                                                          add a person to the roster
  study session protocols/example-quick.toml --participant sub-01
                                                          run a person's live session
  study replay studies/example-quick-live.sqlite          check a recorded session replays exactly
  study calibrate studies/example-quick-live.sqlite       fit teacher models to its live participants
  study compare studies/ elsewhere/                       check that two runs of the same studies agree
  study demo                                              all of it on a small protocol
  study reproduce --scale quick                           every experiment of the thesis and its pages
  study chapter4 --scale quick                            one chapter's experiments and its page
  study power protocols/ch3-fig3-5a-cartpole-keyboard.toml
                                                          how many participants a paired comparison needs
"""


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else argv
    args = parser.parse_args(argv)
    try:
        return args.command(args)
    except StudyError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"\ninterrupted: {after_interrupt(argv)}", file=sys.stderr)
        return 130


def after_interrupt(argv: list[str]) -> str:
    """What an interruption of ``study ARGV`` kept, and the command that continues it."""
    if argv[:1] in (["simulate"], ["session"]):
        again = [a for a in argv if a not in ("--overwrite", "--new-session")] + (["--resume"] * ("--resume" not in argv))
        return f"every finished episode is recorded; continue with: study {shlex.join(again)}"
    if argv[:1] == ["power"]:
        again = [a for a in argv if a != "--overwrite"]
        return f"every finished episode of the pool is recorded; continue with: study {shlex.join(again)}"
    if argv[:1] in (["reproduce"], ["demo"]) or argv[:1] in ([f"chapter{n}"] for n in EXPERIMENTS):
        return f"every finished episode is recorded; the same command continues: study {shlex.join(argv)}"
    return "nothing was left half-written"


def build_parser() -> argparse.ArgumentParser:
    formatter = argparse.RawDescriptionHelpFormatter
    parser = argparse.ArgumentParser(prog="study", description=DESCRIPTION, formatter_class=formatter)
    commands = parser.add_subparsers(title="commands", metavar="COMMAND", required=True)
    for command in (validate, simulate, report, demo, participants, export, reproduce, power, session, replay,
                    calibrate, compare):
        command.add_parser(commands, formatter)
    return parser


