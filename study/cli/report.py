"""``study report``: a study file's HTML report."""

from __future__ import annotations

import argparse
import textwrap
from pathlib import Path


def add_parser(commands: argparse._SubParsersAction, formatter: type[argparse.HelpFormatter]) -> None:
    """Add ``study report`` to the ``study`` command's subcommands."""
    report = commands.add_parser("report", help="build a study file's HTML report", formatter_class=formatter,
                                 description=textwrap.dedent("""\
        Build one self-contained HTML page from a study file: learning curves with 95% bootstrap
        intervals, episodes to criterion (censored runs marked), the difference to the reference
        condition, the thesis's claims beside this study's numbers, the parameters and provenance.

        example:
          study report studies/ch3-ablation-cartpole.sqlite --out reports-out"""))
    report.add_argument("study_file", type=Path, metavar="STUDY_DB")
    report.add_argument("--out", type=Path, metavar="DIR", help="folder of report.html (default: beside the study file)")
    report.set_defaults(command=run_report)


def run_report(args: argparse.Namespace) -> int:
    # Imported when the command runs, not to build the parser (see study.cli).
    from reports.build import build_report

    print(f"report: {build_report(args.study_file, args.out)}")
    return 0
