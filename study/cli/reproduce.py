"""``study reproduce``: every experiment of the thesis's chapters with simulated participants,
the chapter pages and the whole-thesis page; ``study chapterN``, the same for one chapter.

Each protocol of :data:`reports.experiments.EXPERIMENTS` is simulated into ``OUT/<study>.sqlite``
(a study already there is resumed, so an interrupted job continues and a finished one is
reused); then each chapter's page, each study's own report and ``index.html`` are built in
``OUT/report``.
"""

from __future__ import annotations

import argparse
import sys
import textwrap
import time
from pathlib import Path

from reports.experiments import EXPERIMENTS
from study.cli.simulate import add_cluster_options, on_cluster
from study.protocol.scale import SCALES


def add_parser(commands: argparse._SubParsersAction, formatter: type[argparse.HelpFormatter]) -> None:
    """Add ``study reproduce`` to the ``study`` command's subcommands."""
    chapters = ", ".join(str(n) for n in EXPERIMENTS)
    reproduce = commands.add_parser("reproduce", help="simulate every experiment of the thesis and build its pages",
                                    formatter_class=formatter, description=textwrap.dedent(f"""\
        Run every protocol of the chapters the platform covers (now: {chapters}) with its simulated
        participants, and build one page per chapter (every figure, the parameter tables, Table
        4.2 for chapter 4, Tables 5.1 and 5.2 for chapter 5, the thesis's claims beside our
        numbers, and on chapter 3's page a second column of the same claims judged with
        human-like teachers and operators calibrated on Figure 3.5a only), each study's own report, and
        index.html, the whole thesis with one claims summary. Studies already in OUT are resumed,
        never overwritten, so the same command continues an interrupted job and rebuilds the
        pages of a finished one. Measured on two cores: every chapter at --scale quick about
        ten minutes (chapter 4 alone about four); at --scale full, chapter 3 about
        two hours, chapter 4 about 90 minutes, chapter 5 about 50 minutes. Each experiment's
        time is printed as it ends.

        --markdown also writes OUT/report/results.md and prints it: the README's results
        tables, made from the same records as the pages.

        --workers N simulates every experiment on one local Dask cluster of N worker processes,
        --scheduler ADDRESS on a running Dask cluster (see study simulate --help); the records
        are those of a serial run.

        examples:
          study reproduce --scale quick
          study reproduce --chapter 4 --scale quick
          study reproduce --out thesis-full --markdown
          study reproduce --scale quick --workers 4
          study reproduce --scheduler tcp://192.168.1.10:8786"""))
    reproduce.add_argument("--chapter", type=int, choices=sorted(EXPERIMENTS), action="append", metavar="N",
                           help=f"only this chapter ({chapters}); repeat for several (default: all)")
    add_options(reproduce, "thesis")
    reproduce.set_defaults(command=run_reproduce)
    for number, experiments in EXPERIMENTS.items():
        one = commands.add_parser(f"chapter{number}", help=f"the same for chapter {number} alone, into ./chapter{number}",
                                  formatter_class=formatter, description=textwrap.dedent(f"""\
            study reproduce --chapter {number} --out chapter{number}: simulate each of the
            {len(experiments)} experiments of the thesis's chapter {number} and build chapter{number}.html,
            every figure and table of the chapter with the thesis's claims beside our numbers.

            examples:
              study chapter{number} --scale quick
              study chapter{number} --out chapter{number}-full --markdown
              study chapter{number} --workers 4"""))
        add_options(one, f"chapter{number}")
        one.set_defaults(command=run_reproduce, chapter=[number])


def add_options(parser: argparse.ArgumentParser, out: str) -> None:
    """The options ``study reproduce`` and ``study chapterN`` share."""
    parser.add_argument("--scale", choices=SCALES, default="full",
                        help="full: the thesis's numbers (default); quick: a small run of every experiment")
    parser.add_argument("--out", type=Path, default=Path(out), metavar="DIR",
                        help=f"folder of the study files and the pages (default: ./{out})")
    parser.add_argument("--markdown", action="store_true", help="also write and print the README's results tables")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")
    add_cluster_options(parser)


def run_reproduce(args: argparse.Namespace) -> int:
    # Imported when the command runs, not to build the parser (see study.cli).
    from reports.chapter import CHAPTERS, build_chapter
    from reports.thesis import build_thesis, results_markdown
    from study.filesystem import write_atomically

    pages = []
    with on_cluster(args) as client:  # one cluster for every experiment
        for number in args.chapter or sorted(CHAPTERS):
            chapter = CHAPTERS[number]
            files = [run_experiment(label, name, args, client) for label, name in chapter.studies()]
            pages.append(build_chapter(chapter, files, args.out / "report"))
            print(f"chapter {number}: {pages[-1].page.resolve()}", file=sys.stderr)
    if args.markdown:
        markdown = results_markdown(pages)
        write_atomically(args.out / "report" / "results.md", markdown)
        print(markdown)
    print(f"report: {build_thesis(pages, args.out / 'report').resolve()}", file=sys.stderr)
    return 0


def run_experiment(figure: str, name: str, args: argparse.Namespace, client=None) -> Path:
    """Simulate one protocol into OUT, resuming what is there, on the Dask ``client``'s cluster if
    given (:func:`study.cli.simulate.on_cluster`); returns its study file."""
    # Imported when the command runs, not to build the parser (see study.cli).
    from reports.chapter import heading
    from reports.claims import METRICS as CLAIM_METRICS
    from study.protocol.files import load, protocol_file
    from study.running import simulate, study_path

    source = load(protocol_file(f"{name}.toml"), CLAIM_METRICS)
    path = study_path(source.protocol, args.out, args.scale)
    start = time.perf_counter()
    simulate(source, args.out, resume=path.exists(), progress=not args.no_progress, scale=args.scale, client=client)
    print(f"{heading(figure)}: {path} ({time.perf_counter() - start:.0f} s)", file=sys.stderr)
    return path
