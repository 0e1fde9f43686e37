"""``study compare``: are two study files, or two folders of them, the same study?"""

from __future__ import annotations

import argparse
import sys
import textwrap
from pathlib import Path


def add_parser(commands: argparse._SubParsersAction, formatter: type[argparse.HelpFormatter]) -> None:
    """Add ``study compare`` to the ``study`` command's subcommands."""
    compare = commands.add_parser("compare", help="compare two study files' records table by table",
                                  formatter_class=formatter, description=textwrap.dedent("""\
        Compare the records of two study files table by table: the runs, episodes, traces,
        snapshots, input events, metrics and drawn parameters, not meta, the simulations' log or
        wall-clock times. Arrays are compared as arrays, whatever codec packed them; snapshots at
        the episodes both files keep. Each table is identical or says where it first differs.
        Two folders compare each study file of the first with the file of that name in the
        second. Exits with 0 when everything compared is identical, 1 otherwise.

        Use it to check that a study reproduces: the same protocol and seed on another machine,
        with --workers, after an interruption, or before and after a change of the code.

        examples:
          study compare studies/example-quick-quick.sqlite elsewhere/example-quick-quick.sqlite
          study compare before/ after/"""))
    compare.add_argument("first", type=Path, metavar="STUDY_DB", help="a study file, or a folder of them")
    compare.add_argument("second", type=Path, metavar="OTHER", help="a study file, or a folder of them")
    compare.set_defaults(command=run_compare)


def run_compare(args: argparse.Namespace) -> int:
    # Imported when the command runs, not to build the parser (see study.cli).
    from study.compare import compare
    from study.errors import StudyError

    pairs = _pairs(args.first, args.second)
    same = True
    for first, second in pairs:
        print(f"{first} and {second}:")
        if not second.exists():
            print(f"  {second} does not exist")
            same = False
            continue
        try:
            tables = compare(first, second)
        except StudyError as err:
            print(f"  {err}")
            same = False
            continue
        for table in tables:
            print(f"  {table.describe()}")
        same &= all(t.difference is None for t in tables)
    if args.first.is_dir():
        print(f"every study of {args.first} is identical in {args.second}" if same else "some studies differ",
              file=sys.stderr)
    return 0 if same else 1


def _pairs(first: Path, second: Path) -> list[tuple[Path, Path]]:
    """The study files to compare: the two given, or each of a folder's with its namesake."""
    from study.errors import StudyError

    if first.is_dir() != second.is_dir():
        raise StudyError(f"compare two study files or two folders: {first} and {second} are one of each")
    if not first.is_dir():
        return [(first, second)]
    files = sorted(first.glob("*.sqlite"))
    if not files:
        raise StudyError(f"{first} holds no study file (*.sqlite)")
    return [(f, second / f.name) for f in files]
