"""``study session``: one participant's live session in a window."""

from __future__ import annotations

import argparse
import sys
import textwrap
from pathlib import Path


def add_parser(commands: argparse._SubParsersAction, formatter: type[argparse.HelpFormatter]) -> None:
    """Add ``study session`` to the ``study`` command's subcommands."""
    session = commands.add_parser("session", help="run one participant's live session in a window",
                                  formatter_class=formatter, description=textwrap.dedent("""\
        Run a participant's whole session of a protocol in a window: for each condition, in the
        participant's counterbalanced order (their position in the roster picks the row of the
        Williams square), every stage in turn: instructions, demo, practice, teaching, breaks.
        Everything is recorded in OUT/<study name>-live.sqlite, one episode at a time, with every
        key press and the timing of the control loop.

        During the session: SPACE starts each episode, P pauses, Esc stops the session (after a
        confirmation), and closing the window stops it too. In the 3-D dribbling the teacher moves
        the ball: a click on the field puts it there, B just in front of the robot (each placement
        is recorded, and replayed). Every completed episode is kept:
        --resume continues an interrupted session at the first unfinished episode. A participant
        who finished is refused unless --new-session is given.

        examples:
          study session protocols/example-quick.toml --participant sub-03
          study session protocols/example-quick.toml --participant sub-03 --resume
          study session protocols/example-quick.toml --participant sub-01 --fullscreen"""))
    session.add_argument("protocol", type=Path, metavar="PROTOCOL")
    session.add_argument("--participant", required=True, metavar="ID", help="the participant's roster ID, e.g. sub-03")
    session.add_argument("--out", type=Path, default=Path("studies"), metavar="DIR",
                         help="folder of the live study file (default: ./studies)")
    session.add_argument("--roster", type=Path, default=Path("participants"), metavar="DIR",
                         help="folder of participants.tsv (default: ./participants)")
    session.add_argument("--size", type=window_size, default=(800, 600), metavar="WxH",
                         help="window size in pixels (default: 800x600)")
    session.add_argument("--fullscreen", action="store_true", help="fill the screen")
    mode = session.add_mutually_exclusive_group()
    mode.add_argument("--resume", action="store_true", help="continue the participant's interrupted session")
    mode.add_argument("--new-session", action="store_true",
                      help="start another session for a participant who already has one (runs labelled <ID>_ses-<n>)")
    session.add_argument("--camera", type=int, metavar="N",
                         help="webcam number for gesture conditions (needs the 'gestures' extra)")
    session.add_argument("--no-realtime", action="store_true",
                         help="do not ask the OS for real-time scheduling (asked for by default, so that other "
                              "programs cannot delay a control step)")
    session.add_argument("--no-pacing", action="store_true",
                         help="for tests and automated checks only: step as fast as possible (timing is still recorded)")
    session.set_defaults(command=run_session_command)


def window_size(text: str) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT in pixels, such as 800x600, got {text!r}") from None
    if width < 320 or height < 240:
        raise argparse.ArgumentTypeError(f"the window must be at least 320x240, got {text}")
    return width, height


def run_session_command(args: argparse.Namespace) -> int:
    # Imported when the command runs, not to build the parser (see study.cli).
    from reports.claims import METRICS as CLAIM_METRICS
    from study.live.inputs import InputUnavailable
    from study.live.session import SessionError, SessionOptions, run_session
    from study.protocol.files import load

    load(args.protocol, CLAIM_METRICS)  # the whole protocol is checked before a participant sits down
    recogniser = None
    try:
        if args.camera is not None:
            from study.live.camera import CameraRecogniser

            recogniser = CameraRecogniser(args.camera)
        options = SessionOptions(size=args.size, fullscreen=args.fullscreen, resume=args.resume,
                                 new_session=args.new_session, pace=not args.no_pacing,
                                 realtime=not args.no_realtime, recogniser=recogniser)
        result = run_session(args.protocol, args.participant, args.out, args.roster, options)
    except (SessionError, InputUnavailable) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    finally:
        if recogniser is not None:
            recogniser.close()
    print(f"{result.label}: session {result.status}, {result.episodes} episodes recorded in this sitting; "
          f"study file {result.path}")
    return 0 if result.status == "finished" else 1
