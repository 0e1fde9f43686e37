"""``study export``: a study file as a BIDS-style tree."""

from __future__ import annotations

import argparse
import textwrap
from pathlib import Path


def add_parser(commands: argparse._SubParsersAction, formatter: type[argparse.HelpFormatter]) -> None:
    """Add ``study export`` to the ``study`` command's subcommands."""
    export = commands.add_parser("export", help="write a study file as a BIDS-style tree", formatter_class=formatter,
                                 description=textwrap.dedent("""\
        Write a study file as a BIDS-style tree of behavioural data: dataset_description.json,
        participants.tsv (with the roster's demographics when --roster is given), and for each
        participant sub-<label>/beh/ with one _events.tsv (episodes and input events, onsets in
        seconds) and one _beh.tsv (one row per episode) per run, each with its JSON sidecar.
        A person with runs of several live sessions gets sub-<label>/ses-<n>/beh/ for each, and
        a sub-<label>_sessions.tsv with each session's start and status. Autonomous learners'
        runs go to sourcedata/autonomous/. The tree's README.md says how onsets are computed.
        OUT must be new or empty: nothing is ever overwritten.

        examples:
          study export studies/example-quick.sqlite --bids bids/example-quick
          study export studies/my-study.sqlite --bids bids/my-study --roster participants"""))
    export.add_argument("study_file", type=Path, metavar="STUDY_DB")
    export.add_argument("--bids", type=Path, required=True, metavar="OUT", help="folder of the tree (new or empty)")
    export.add_argument("--roster", type=Path, metavar="DIR",
                        help="roster folder (participants.tsv) whose demographics to include")
    export.set_defaults(command=run_export)


def run_export(args: argparse.Namespace) -> int:
    # Imported when the command runs, not to build the parser (see study.cli).
    from study.export import SIMULATED_ID, export_bids

    summary = export_bids(args.study_file, args.bids, args.roster)
    print(f"wrote {summary.out}: {len(summary.participants)} participants, {summary.runs} runs"
          + (f", {summary.autonomous_runs} autonomous runs in sourcedata/autonomous" if summary.autonomous_runs else ""))
    for pid, numbers in summary.sessions.items():
        print(f"{pid}: sessions {', '.join(map(str, numbers))}, in {pid}/ses-<n>/ with {pid}/{pid}_sessions.tsv")
    if summary.not_in_roster:
        print(f"note: {', '.join(summary.not_in_roster)} not in the roster {args.roster}: their demographics are n/a")
    if args.roster is None and any(not SIMULATED_ID.match(p) for p in summary.participants):
        print("note: no --roster given: the participants' demographics are n/a")
    if summary.unrecorded_runs:
        print(f"note: {summary.unrecorded_runs} planned runs have no recorded episode yet and are not in the tree")
    return 0
