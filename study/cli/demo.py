"""``study demo``: the quick example protocol simulated, and its report."""

from __future__ import annotations

import argparse
import textwrap
from pathlib import Path


def add_parser(commands: argparse._SubParsersAction, formatter: type[argparse.HelpFormatter]) -> None:
    """Add ``study demo`` to the ``study`` command's subcommands."""
    demo = commands.add_parser("demo", help="simulate the quick example protocol and build its report",
                               formatter_class=formatter, description=textwrap.dedent("""\
        Run protocols/example-quick.toml with its simulated participants and build its report,
        then print where the report is. Run again, it reuses the recorded study and rebuilds
        the report."""))
    demo.add_argument("--out", type=Path, default=Path("coach-study-demo"), metavar="DIR",
                      help="folder for the study file and report (default: ./coach-study-demo)")
    demo.set_defaults(command=run_demo)


def run_demo(args: argparse.Namespace) -> int:
    # Imported when the command runs, not to build the parser (see study.cli).
    from reports.build import build_report
    from reports.claims import METRICS as CLAIM_METRICS
    from study.protocol.files import load, protocol_file
    from study.running import simulate, study_path

    source = load(protocol_file("example-quick.toml"), CLAIM_METRICS)
    path = simulate(source, args.out, resume=study_path(source.protocol, args.out).exists())
    print(f"study file: {path.resolve()}")
    print(f"report: {build_report(path, args.out / 'report').resolve()}")
    return 0
