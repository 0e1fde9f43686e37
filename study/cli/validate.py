"""``study validate``: check protocol files and show what they would run."""

from __future__ import annotations

import argparse
import sys
import textwrap
from pathlib import Path


def add_parser(commands: argparse._SubParsersAction, formatter: type[argparse.HelpFormatter]) -> None:
    """Add ``study validate`` to the ``study`` command's subcommands."""
    validate = commands.add_parser("validate", help="check protocol files and show what they would run",
                                   formatter_class=formatter, description=textwrap.dedent("""\
        Check protocol files against the schema. Each problem is reported with the file, the key,
        what was expected and, for names, the valid choices. A valid protocol is summarised: its
        conditions, stages and how many runs and episodes it plans.

        example:
          study validate protocols/*.toml"""))
    validate.add_argument("protocols", nargs="+", type=Path, metavar="PROTOCOL")
    validate.set_defaults(command=run_validate)


def run_validate(args: argparse.Namespace) -> int:
    # Imported when the command runs, not to build the parser (see study.cli).
    from reports.claims import METRICS as CLAIM_METRICS
    from study.protocol.files import ProtocolError, load
    from study.running.budget import largest_batch

    failed = 0
    for path in args.protocols:
        try:
            protocol = load(path, CLAIM_METRICS).protocol
        except ProtocolError as err:
            print(err, file=sys.stderr)
            failed += 1
            continue
        runs, episodes = protocol.planned()
        conditions = ", ".join(c.id for c in protocol.conditions)
        taught = any(not c.autonomous for c in protocol.conditions)
        people = f"{protocol.participants.simulated} simulated participants" if taught else "autonomous learners only"
        print(f"{path}: valid. Task {protocol.task.name}; conditions {conditions}; {people}; {runs:,} runs, "
              f"{episodes:,} episodes planned; largest batch {largest_batch(protocol).describe()}.")
    return 1 if failed else 0
