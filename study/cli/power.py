"""``study power``: how many participants a paired comparison of the protocol needs."""

from __future__ import annotations

import argparse
import textwrap
from pathlib import Path


def add_parser(commands: argparse._SubParsersAction, formatter: type[argparse.HelpFormatter]) -> None:
    """Add ``study power`` to the ``study`` command's subcommands."""
    power = commands.add_parser("power", help="estimate how many participants a paired comparison needs",
                                formatter_class=formatter, description=textwrap.dedent("""\
        Estimate the power of the paired comparison the protocol's [analysis.power] names: the
        difference, participant by participant, between two conditions (COACH against
        teleoperation, say), tested two-sided with a paired t-test and Wilcoxon's signed-rank test.

        The two conditions are simulated once for a pool of simulated participants (4 × the largest
        N unless the table gives 'pool') into OUT/<study name>-power.sqlite; a pool already there is
        resumed, so an interrupted run continues and a finished one is reused. Then, for each N,
        many subsets of N participants are drawn from the pool (seeded by the study seed), and the
        power is the share of subsets whose test rejects at alpha. It prints the table (N, power,
        its Monte Carlo standard error) and the smallest N reaching the target, and writes
        OUT/<study name>-power.csv, .svg and .png.

        Subsets of one pool share participants: the standard error is that of the share for this
        pool, and the pool's simulated participants differ only by their seeds.

        The protocol names the effect, for example:
          [analysis.power]
          condition = "coach"
          reference = "teleoperation"
          participants = [5, 10, 15, 20]   # the N to try
          alpha = 0.05
          target = 0.8

        examples:
          study power protocols/ch3-fig3-5a-cartpole-keyboard.toml
          study power protocols/ch3-fig3-5a-cartpole-keyboard.toml --out /tmp/power --no-progress"""))
    power.add_argument("protocol", type=Path, metavar="PROTOCOL")
    power.add_argument("--out", type=Path, default=Path("studies"), metavar="DIR",
                       help="folder of the pool's study file, the table and the figures (default: ./studies)")
    power.add_argument("--overwrite", action="store_true",
                       help="simulate the pool afresh; its existing study file is renamed *.replaced-<time>, never deleted")
    power.add_argument("--no-progress", action="store_true", help="no progress bar")
    power.set_defaults(command=run_power)


def run_power(args: argparse.Namespace) -> int:
    # Imported when the command runs, not to build the parser (see study.cli).
    from reports.claims import METRICS as CLAIM_METRICS
    from reports.power import analyse_power, summary_lines, write_power
    from study.protocol.files import ProtocolError, load
    from study.protocol.scale import POWER
    from study.running import simulate, study_path
    from study.store import set_aside

    protocol_file = load(args.protocol, CLAIM_METRICS)
    if protocol_file.protocol.analysis.power is None:
        raise ProtocolError(f"{args.protocol}: no [analysis.power] table; name the effect there, e.g. "
                            'condition = "coach" and reference = "teleoperation" (see study power --help)')
    path = study_path(protocol_file.protocol, args.out, POWER)
    if args.overwrite and path.exists():
        print(f"moved the existing study file to {set_aside(path)}")
    path = simulate(protocol_file, args.out, resume=path.exists(), progress=not args.no_progress, scale=POWER)
    analysis = analyse_power(path)
    print(f"study file of the pool: {path}")
    print("\n".join(summary_lines(analysis)))
    written = write_power(analysis, path.with_suffix(""))
    print("wrote " + ", ".join(str(p) for p in written))
    return 0
