"""``study simulate``: run a protocol with simulated participants into a study file."""

from __future__ import annotations

import argparse
import textwrap
from pathlib import Path

from study.protocol.limits import MAX_PARTICIPANTS
from study.protocol.scale import SCALES


def add_parser(commands: argparse._SubParsersAction, formatter: type[argparse.HelpFormatter]) -> None:
    """Add ``study simulate`` to the ``study`` command's subcommands."""
    sim = commands.add_parser("simulate", help="run a protocol with simulated participants",
                              formatter_class=formatter, description=textwrap.dedent("""\
        Run every run of a protocol with simulated participants and record it in one study file,
        OUT/<study name>.sqlite. Each episode is committed as it ends: if the run is interrupted
        (Ctrl-C, a crash, a full disk), --resume continues from the last recorded episode and gives
        the same records as an uninterrupted run. A run's state is kept every [record]
        snapshot_every-th episode, so a resume first simulates again, and checks, the episodes
        recorded after the last kept one.

        examples:
          study simulate protocols/ch3-ablation-cartpole.toml
          study simulate protocols/ch3-ablation-cartpole.toml --participants 3 --out /tmp/try
          study simulate protocols/ch3-ablation-cartpole.toml --resume"""))
    sim.add_argument("protocol", type=Path, metavar="PROTOCOL")
    sim.add_argument("--participants", type=positive, metavar="N",
                     help="number of simulated participants (default: the protocol's)")
    sim.add_argument("--out", type=Path, default=Path("studies"), metavar="DIR",
                     help="folder of the study file (default: ./studies)")
    mode = sim.add_mutually_exclusive_group()
    mode.add_argument("--resume", action="store_true", help="continue an interrupted study file")
    mode.add_argument("--overwrite", action="store_true",
                      help="start afresh; an existing study file is renamed *.replaced-<time>, never deleted")
    sim.add_argument("--scale", choices=SCALES, default="full",
                     help="full: the protocol's numbers; quick: at most 3 participants, 1 run per stage, a fifth "
                          "of the episodes, episodes of at most 1,000 steps (file <name>-quick.sqlite)")
    sim.add_argument("--no-progress", action="store_true", help="no progress bar")
    sim.set_defaults(command=run_simulate)


def positive(text: str) -> int:
    """A number of participants: a whole number from 1 to :data:`~study.protocol.limits.MAX_PARTICIPANTS`."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if not 1 <= value <= MAX_PARTICIPANTS:
        raise argparse.ArgumentTypeError(f"expected 1 to {MAX_PARTICIPANTS:,}, got {text}")
    return value


def run_simulate(args: argparse.Namespace) -> int:
    # Imported when the command runs, not to build the parser (see study.cli).
    from reports.claims import METRICS as CLAIM_METRICS
    from study.protocol.files import load
    from study.running import simulate, study_path
    from study.store import set_aside

    protocol_file = load(args.protocol, CLAIM_METRICS)
    path = study_path(protocol_file.protocol, args.out, args.scale)
    if args.overwrite and path.exists():
        print(f"moved the existing study file to {set_aside(path)}")
    path = simulate(protocol_file, args.out, args.participants, args.resume, progress=not args.no_progress,
                    scale=args.scale)
    print(f"recorded {path}\nbuild its report with: study report {path}")
    return 0
