"""``study simulate``: run a protocol with simulated participants into a study file."""

from __future__ import annotations

import argparse
import textwrap
from contextlib import AbstractContextManager, nullcontext
from pathlib import Path

from study.errors import StudyError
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

        The runs are simulated in this process, one condition and stage after another; --workers N
        simulates them on a local Dask cluster of N worker processes, --scheduler ADDRESS on a
        running Dask cluster, whose workers may be on other machines with the same code installed
        (the README's "Running in parallel and on a cluster" starts one). The workers are sent the
        runs' states and send back their episodes; only this process writes the study file, and
        it records what a serial simulation records, whatever the workers. A study started one way
        resumes any way.

        examples:
          study simulate protocols/ch3-ablation-cartpole.toml
          study simulate protocols/ch3-ablation-cartpole.toml --participants 3 --out /tmp/try
          study simulate protocols/ch3-ablation-cartpole.toml --resume
          study simulate protocols/ch3-ablation-cartpole.toml --workers 4
          study simulate protocols/ch3-ablation-cartpole.toml --scheduler tcp://192.168.1.10:8786"""))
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
    add_cluster_options(sim)
    sim.set_defaults(command=run_simulate)


def add_cluster_options(parser: argparse.ArgumentParser) -> None:
    """--workers and --scheduler: where the simulations run (:func:`on_cluster`)."""
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", metavar="N",
                       help="simulate on a local Dask cluster of N worker processes of one thread each "
                            "(default: in this process)")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="simulate on the running Dask cluster whose scheduler is at ADDRESS, such as "
                            "tcp://HOST:8786")


def positive(text: str) -> int:
    """A number of participants: a whole number from 1 to :data:`~study.protocol.limits.MAX_PARTICIPANTS`."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if not 1 <= value <= MAX_PARTICIPANTS:
        raise argparse.ArgumentTypeError(f"expected 1 to {MAX_PARTICIPANTS:,}, got {text}")
    return value


def worker_count(text: str) -> int:
    """A number of worker processes: a whole number from 1."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise StudyError(f"--workers: expected a whole number of worker processes, at least 1, got {text!r}")
    return value


def on_cluster(args: argparse.Namespace) -> AbstractContextManager:
    """The Dask client that --workers or --scheduler asks for, as a context to enter (which
    starts the workers or connects); without either, a context of None: simulate here, and
    import no Dask. An impossible --workers is refused at once."""
    if args.workers is None and args.scheduler is None:
        return nullcontext()
    workers = None if args.workers is None else worker_count(args.workers)
    from study.running.distributed import cluster

    return cluster(workers, args.scheduler)


def run_simulate(args: argparse.Namespace) -> int:
    # Imported when the command runs, not to build the parser (see study.cli).
    from reports.claims import METRICS as CLAIM_METRICS
    from study.protocol.files import load
    from study.running import simulate, study_path
    from study.store import set_aside

    where = on_cluster(args)
    protocol_file = load(args.protocol, CLAIM_METRICS)
    path = study_path(protocol_file.protocol, args.out, args.scale)
    with where as client:  # before the study file is touched: a cluster not had writes nothing
        if args.overwrite and path.exists():
            print(f"moved the existing study file to {set_aside(path)}")
        path = simulate(protocol_file, args.out, args.participants, args.resume, progress=not args.no_progress,
                        scale=args.scale, client=client)
    print(f"recorded {path}\nbuild its report with: study report {path}")
    return 0
