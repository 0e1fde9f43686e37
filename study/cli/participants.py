"""``study participants add|list``: the roster of people who take part."""

from __future__ import annotations

import argparse
import textwrap
from pathlib import Path


def add_parser(commands: argparse._SubParsersAction, formatter: type[argparse.HelpFormatter]) -> None:
    """Add ``study participants`` to the ``study`` command's subcommands."""
    participants = commands.add_parser("participants", help="add participants to the roster, or list them",
                                       formatter_class=formatter, description=textwrap.dedent("""\
        The roster, participants/participants.tsv (BIDS style, with its participants.json sidecar),
        holds one row per person: an ID such as sub-03, their age, occupation and group. Never
        their name. Simulated participants (sub-sim01, ...) are not in the roster.

        examples:
          study participants add sub-03 --age 27 --occupation student --group A
          study participants list"""))
    actions = participants.add_subparsers(title="actions", metavar="ACTION", required=True)

    add = actions.add_parser("add", help="add one participant to the roster", formatter_class=formatter,
                             description=textwrap.dedent("""\
        Add one participant to the roster. The ID must be new and look like sub-01 (letters and
        digits after 'sub-'); the age is in whole years; the group is a short label of the design.
        The file is rewritten atomically: if the write fails, the roster is as it was.

        example:
          study participants add sub-03 --age 27 --occupation student --group A"""))
    add.add_argument("participant_id", metavar="ID", help="e.g. sub-03")
    add.add_argument("--age", required=True, metavar="YEARS", help="age in whole years")
    add.add_argument("--occupation", required=True, help="e.g. student, engineer")
    add.add_argument("--group", required=True, help="short label of the participant's group, e.g. A")
    add.add_argument("--roster", type=Path, default=Path("participants"), metavar="DIR",
                     help="folder of participants.tsv (default: ./participants)")
    add.set_defaults(command=run_add)

    show = actions.add_parser("list", help="show the roster as a table", formatter_class=formatter,
                              description=textwrap.dedent("""\
        Show every participant of the roster, one per line.

        example:
          study participants list --roster participants"""))
    show.add_argument("--roster", type=Path, default=Path("participants"), metavar="DIR",
                      help="folder of participants.tsv (default: ./participants)")
    show.set_defaults(command=run_list)


def run_add(args: argparse.Namespace) -> int:
    # Imported when the command runs, not to build the parser (see study.cli).
    from study.roster import Roster

    roster = Roster.load(args.roster)
    row = roster.add(args.participant_id, args.age, args.occupation, args.group)
    print(f"added {row.participant_id} ({row.describe()}) to {roster.path}; "
          f"{len(roster.participants)} participants in the roster")
    return 0


def run_list(args: argparse.Namespace) -> int:
    from study.roster import Roster  # when the command runs (see study.cli)

    roster = Roster.load(args.roster)
    if not roster.participants:
        print(f"{roster.path}: no participants yet; add one with: study participants add sub-01 "
              "--age 27 --occupation student --group A")
        return 0
    print(roster.frame().to_string(index=False))
    print(f"\n{len(roster.participants)} participants in {roster.path}")
    return 0
