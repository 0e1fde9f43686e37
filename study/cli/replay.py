"""``study replay``: re-run recorded live sessions and check that every episode matches."""

from __future__ import annotations

import argparse
import textwrap
from pathlib import Path


def add_parser(commands: argparse._SubParsersAction, formatter: type[argparse.HelpFormatter]) -> None:
    """Add ``study replay`` to the ``study`` command's subcommands."""
    replay = commands.add_parser("replay", help="re-run recorded live sessions and check their returns",
                                 formatter_class=formatter, description=textwrap.dedent("""\
        Re-run the live sessions of a study file from their seeds and their recorded input
        events, each delivered at the control step where it was applied, and print for every
        episode whether its return (and, at a run's end, the learner's state) matches the
        record exactly. Exits with 1 if any episode differs.

        examples:
          study replay studies/example-quick-live.sqlite
          study replay studies/example-quick-live.sqlite --participant sub-03 --show"""))
    replay.add_argument("study_file", type=Path, metavar="SESSION_DB")
    replay.add_argument("--participant", metavar="ID", help="only this participant's sessions")
    replay.add_argument("--show", action="store_true", help="show the replay in a window, at the live pace")
    replay.set_defaults(command=run_replay_command)


def run_replay_command(args: argparse.Namespace) -> int:
    # Imported when the command runs, not to build the parser (see study.cli).
    from study.live.replay import replay_study

    results = replay_study(args.study_file, args.participant, args.show)
    differ = [r for r in results if not r.matches]
    print(f"{len(results)} episodes replayed: {len(results) - len(differ)} the same, {len(differ)} different")
    return 1 if differ else 0
