"""A live session: one participant goes through the protocol's whole scripted sequence.

For each condition, in the participant's counterbalanced order, every stage of the protocol in
turn: instructions (the stage's text, then the condition's own instructions and its keys), the
demo (the task's oracle performs the task for the stage's ``seconds``: the thesis's "video"),
practice and teaching runs (one episode at a time, each started with SPACE), evaluation runs
(the final policy, frozen, run without the participant and without pacing), and breaks (the
stage's text and a countdown of its ``seconds``). Then the end screen.

Each run is a :class:`~study.running.batch.Batch` of one (B = 1) with a :class:`~study.live.inputs.LiveSource`,
paced by a :class:`~study.live.clock.ControlClock`; every completed episode is committed with
its input events and timing before the next one starts.

The study file
--------------
``OUT/<study name>-live.sqlite``: one per protocol, holding every participant's sessions, apart
from simulated studies (``<study name>.sqlite``). Its ``sessions`` table has a row per session:
participant, their index, session number, the runs' label, the condition order, whether paced,
start and end times, and status (running, finished, aborted).

The participant's index (the row of the Williams square, and the first number of every run's
spawn key) is their position in the roster (``participants.tsv``, from 0), fixed in the study file
at their first session. A roster edited so that a new participant would take an index already
recorded for another is refused. With the same index, a person's runs get the seeds of the
simulated participant of that index (sub-sim03 for index 2).

Sessions of one participant
---------------------------
A participant whose last session was interrupted (aborted, or the process died) continues it
with ``resume=True`` at the first unfinished episode: the learner, the source's state and the
run's generator come back from the last committed snapshot (:meth:`Batch.resume`). A participant
who finished is refused unless ``new_session=True``: the new session's runs are labelled
``<participant>_ses-<n>`` (BIDS's session entity) in the runs table, so the table's
UNIQUE (participant, condition, stage, run) holds, and their spawn keys carry the session as a
fifth number, so the new runs draw new numbers.

During a session: P pauses (the clock stops; the pause is not counted as lateness), Esc asks
for confirmation and aborts, closing the window aborts. The episode in progress at an abort is
not recorded; every completed one is. In a task whose object the teacher may move (the 3-D
dribbling's ball), a click on the field or the task's placement key moves it, on the screen that
starts an episode and during it (:mod:`study.live.placing`).
"""

from __future__ import annotations

import copy
import json
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pygame

from study.interfaces import EpisodeRecord, InputEvent
from study.live import placing
from study.live.clock import (
    ControlClock,
    no_collection,
    request_realtime,
    timing_warning,
)
from study.live.demonstrations import DrawnDemonstrations, drawing_events, path_of
from study.live.inputs import (
    InputUnavailable,
    LiveSource,
    PygameInput,
    SessionTime,
    open_gamepad,
    record_drawing,
)
from study.live.mapping import InputMap, input_map
from study.live.window import FeedbackDisplay, ParticipantWindow, Status
from study.protocol.files import ProtocolFile, load
from study.protocol.plan import Job, condition_order, participant_jobs
from study.protocol.schema import ConditionBase, Protocol
from study.roster import Roster
from study.running import Batch, build_batch, resume_recorded
from study.running.provenance import protocol_sha256, provenance
from study.store import Store, StoreError
from tasks import control_period
from tasks.base import can_place
from tasks.world import world

LEARNING = ("practice", "teaching", "evaluation")
SCREEN_FPS = 30


class SessionError(RuntimeError):
    """A session that cannot start: refused, nothing to resume, an inconsistent roster."""


class SessionAborted(Exception):
    """The experimenter or participant ended the session early."""


@dataclass(frozen=True)
class SessionJob(Job):
    """A run of a live session: its participant label and, from the second session on, a spawn
    key with the session as fifth number."""

    session: int = 1

    @property
    def spawn_key(self) -> tuple[int, ...]:
        key = (self.participant_index, self.condition_index, self.stage_index, self.run)
        return key if self.session == 1 else (*key, self.session - 1)

    @property
    def evaluated_key(self) -> tuple[int, ...]:
        key = (self.participant_index, self.condition_index, self.evaluates, self.run)
        return key if self.session == 1 else (*key, self.session - 1)

    @property
    def demonstrations_key(self) -> tuple[int, ...]:
        key = (self.participant_index, self.condition_index, self.demonstrated, 0)
        return key if self.session == 1 else (*key, self.session - 1)


def session_label(participant: str, session: int) -> str:
    """The runs' participant label: ``sub-03``, then ``sub-03_ses-2`` for a second session."""
    return participant if session == 1 else f"{participant}_ses-{session}"


def session_jobs(protocol: Protocol, index: int, participant: str, session: int) -> list[SessionJob]:
    """The participant's runs, in the order they take them."""
    label = session_label(participant, session)
    return [SessionJob(**{f.name: getattr(job, f.name) for f in fields(job)} | {"participant": label}, session=session)
            for job in participant_jobs(protocol, index)]


def live_path(protocol: Protocol, out_dir: str | Path) -> Path:
    return Path(out_dir) / f"{protocol.study.name}-live.sqlite"


def roster_index(roster: Roster, participant: str) -> int:
    """The participant's position in the roster, from 0; RosterError when they are not in it."""
    roster.get(participant)
    return roster.ids().index(participant)


def session_order(protocol: Protocol, index: int) -> list[str]:
    """The condition ids in the order the participant of ``index`` meets them."""
    return [protocol.conditions[c].id for c in condition_order(protocol, index)]


def open_live_study(protocol_file: ProtocolFile, path: Path, roster: Roster) -> Store:
    """The live study file of a protocol: created at the first session, reopened after."""
    if not path.exists():
        meta = provenance(protocol_file, len(roster.ids())) | {"study_kind": "live"}
        return Store.create(path, meta)
    store = Store.open(path, write=True)
    if store.meta()["protocol_sha256"] != protocol_sha256(protocol_file.text):
        store.close()
        raise StoreError(f"{path} holds sessions of a different protocol text than {protocol_file.source}; run the sessions "
                         "with the original protocol, or record this one in another --out")
    return store


def condition_keymap(condition: ConditionBase, task) -> InputMap:
    """The key map of a condition: its signal, interface, ``hold`` and ``keys``."""
    return input_map(condition.kind.signal, task, condition.hold, condition.interface, condition.keys)


@dataclass(frozen=True)
class Place:
    """Where a session is, as the driver hook sees it before each control step and each screen frame.

    ``screen`` is one of ``instructions``, ``demo``, ``drawing``, ``start-episode``, ``episode``,
    ``pause``, ``confirm-abort``, ``break``, ``welcome-back``, ``end``.
    """

    screen: str
    condition: str | None = None
    stage: str | None = None
    run: int | None = None
    episode: int | None = None
    step: int | None = None
    batch: Batch | None = None
    path: np.ndarray | None = None  # the drawing screen's reference, in window pixels


@dataclass
class SessionOptions:
    """How a session runs.

    Attributes
    ----------
    size : (int, int)
        The window's width and height in pixels.
    fullscreen : bool
    resume : bool
        Continue the participant's interrupted session.
    new_session : bool
        Start a new session for a participant who has one (finished or not).
    pace : bool
        Real-time pacing; False steps as fast as possible, for tests and automated checks only.
    realtime : bool
        Ask the OS for real-time scheduling while the session runs paced
        (:func:`~study.live.clock.request_realtime`).
    driver : callable, optional
        ``driver(place)``, called before every control step and every screen frame: a scripted
        participant (tests, benchmarks) posts pygame events there.
    recogniser : study.participants.gesture.Recogniser, optional
        The gesture recogniser of gesture conditions.
    min_confidence : float
        Gestures recognised with less confidence are recorded as ``rejected`` and not applied.
    timer, sleep : callables
        The clock's time source; a test may use a virtual one.
    """

    size: tuple[int, int] = (800, 600)
    fullscreen: bool = False
    resume: bool = False
    new_session: bool = False
    pace: bool = True
    realtime: bool = True
    driver: Callable[[Place], None] | None = None
    recogniser: object | None = None
    min_confidence: float = 0.5
    timer: Callable[[], float] = time.perf_counter
    sleep: Callable[[float], None] = time.sleep
    log: Callable[[str], None] = field(default=lambda message: print(message, file=sys.stderr))


@dataclass(frozen=True)
class SessionResult:
    path: Path
    session_id: int
    label: str
    status: str
    episodes: int  # committed in this sitting


def run_session(protocol_path: str | Path, participant: str, out_dir: str | Path = "studies",
                roster_dir: str | Path = "participants", options: SessionOptions | None = None) -> SessionResult:
    """Run (or resume) one participant's session; returns how it ended."""
    options = options or SessionOptions()
    protocol_file = load(protocol_path)
    protocol = protocol_file.protocol
    roster = Roster.load(roster_dir)
    index = roster_index(roster, participant)
    path = live_path(protocol, out_dir)
    store = open_live_study(protocol_file, path, roster)
    try:
        session_id, number, index = start_or_resume(store, protocol, participant, index, options)
        session = Session(protocol, store, participant, index, number, options)
        status = "aborted"
        try:
            session.run()
            status = "finished"
        except SessionAborted as reason:
            options.log(f"session aborted ({reason}); every completed episode is recorded. "
                        f"Continue it with: study session {protocol_path} --participant {participant} --resume")
        finally:
            store.set_session_status(session_id, status)
        return SessionResult(path, session_id, session.label, status, session.committed)
    finally:
        store.close()


def start_or_resume(store: Store, protocol: Protocol, participant: str, index: int,
                    options: SessionOptions) -> tuple[int, int, int]:
    """The session to run: (session id, its number, the participant's index); refuses what must not run."""
    sessions = store.sessions()
    mine = sessions[sessions.participant == participant]
    others = sessions[(sessions.participant != participant) & (sessions.participant_index == index)]
    if len(mine):
        recorded = int(mine.participant_index.iloc[0])
        if recorded != index:
            options.log(f"note: {participant} is at position {index} of the roster now, and kept index {recorded} "
                        "from their first session")
            index = recorded
    elif len(others):
        raise SessionError(f"{participant} is at position {index} of the roster, and that index is already "
                           f"{others.participant.iloc[0]}'s in {store.path}: the roster was reordered or a row "
                           "removed; restore its order so that every participant keeps their place")
    last = mine.iloc[-1] if len(mine) else None
    order = session_order(protocol, index)
    if options.resume and options.new_session:
        raise SessionError("choose --resume or --new-session, not both")
    if options.resume:
        if last is None:
            raise SessionError(f"{participant} has no session in {store.path} to resume; start one without --resume")
        if last.status == "finished":
            raise SessionError(f"{participant}'s session {last.session} is finished, there is nothing to resume; "
                               "start another with --new-session")
        store.set_session_status(int(last.session_id), "running")
        return int(last.session_id), int(last.session), index
    if last is not None and not options.new_session:
        if last.status == "finished":
            raise SessionError(f"{participant} finished the protocol on {last.ended} (session {last.session}); "
                               "a participant does not take it twice. To record a new session anyway, add --new-session")
        raise SessionError(f"{participant}'s session {last.session} was interrupted ({last.status}); continue it "
                           "with --resume, or start over in a new session with --new-session")
    if last is not None and last.status == "running":  # the process died: that session ends here
        store.set_session_status(int(last.session_id), "aborted")
    number = 1 if last is None else int(mine.session.max()) + 1
    session_id = store.add_session(participant, index, number, session_label(participant, number), order, options.pace)
    return session_id, number, index


class Session:
    """One sitting of a session: the window, the clock, the input, and the scripted sequence."""

    def __init__(self, protocol: Protocol, store: Store, participant: str, index: int, number: int,
                 options: SessionOptions):
        self.protocol, self.store, self.options = protocol, store, options
        self.participant, self.index, self.number = participant, index, number
        self.label = session_label(participant, number)
        self.task = protocol.task.make()
        self.period = control_period(self.task)
        self.clock = ControlClock(self.period, pace=options.pace, timer=options.timer, sleep=options.sleep)
        row = store.sessions().set_index("label").loc[self.label]
        started = datetime.fromisoformat(row.started)
        offset = (datetime.now(timezone.utc) - started).total_seconds() if row.resumed else 0.0
        self.time = SessionTime(options.timer, max(0.0, offset))
        self.order = json.loads(row.condition_order)
        self.input = PygameInput(self.time)
        self.window: ParticipantWindow | None = None
        self.committed = 0

    # The sequence.

    def run(self) -> None:
        jobs = session_jobs(self.protocol, self.index, self.participant, self.number)
        ids = self.store.add_runs(jobs)
        done = self.store.episodes_done()
        todo = [j for j in jobs if done.get(ids[j.spawn_key], 0) < j.episodes]
        resume_at = None  # screens before the first unfinished run are not shown again
        if any(done.get(ids[j.spawn_key], 0) for j in jobs):
            resume_at = (todo[0].position, todo[0].stage_index) if todo else (math.inf, math.inf)
        self._announce(jobs, done, ids)
        self.check_interfaces(jobs)
        self.window = ParticipantWindow(self.options.size, self.options.fullscreen, self.protocol.study.title)
        try:
            if any(self.protocol.conditions[j.condition_index].interface == "gamepad" for j in todo):
                self.input.joystick = open_gamepad()
            if resume_at is not None and todo:
                condition = self.protocol.conditions[todo[0].condition_index]
                self.screen("welcome-back", f"# Welcome back\nThe session continues with {condition.label}.\n\n"
                            + self.condition_text(condition), condition.id)
            for position, c in enumerate(condition_order(self.protocol, self.index)):
                condition = self.protocol.conditions[c]
                for s, stage in enumerate(self.protocol.stages):
                    if stage.kind in LEARNING or stage.kind == "demonstration":
                        for job in (j for j in jobs if j.condition_index == c and j.stage_index == s):
                            self.play_run(job, ids[job.spawn_key], done.get(ids[job.spawn_key], 0), jobs, ids)
                    elif resume_at is None or (position, s) > resume_at:
                        self.stage_screen(condition, stage, position, s)
            self.screen("end", "# Thank you!\nThe session is over.", footer="Press SPACE to close the window",
                        keys=("space", "escape"))
        finally:
            self.window.close()

    def _announce(self, jobs: list[SessionJob], done: dict, ids: dict) -> None:
        recorded = sum(min(done.get(ids[j.spawn_key], 0), j.episodes) for j in jobs)
        total = sum(j.episodes for j in jobs)
        what = "continues" if recorded else "starts"
        self.options.log(f"{self.label}: session {self.number} {what} ({recorded} of {total} episodes recorded); "
                         f"conditions in the order {', '.join(self.order)}; recording to {self.store.path}")
        if not self.options.pace:
            self.options.log("note: pacing is off (for tests and automated checks): steps run as fast as possible")
        elif self.options.realtime:
            self.options.log(f"scheduling: {request_realtime()}")

    def check_interfaces(self, jobs: list[SessionJob]) -> None:
        """Every condition's key map can be built, and a gesture condition has its recogniser."""
        for c in sorted({j.condition_index for j in jobs}):
            condition = self.protocol.conditions[c]
            try:
                self.keymap(condition)
            except ValueError as err:
                raise SessionError(f"condition {condition.id}: {err}") from None
            taken = set(self.keymap(condition).bindings) | set(self.keymap(condition).select) | {"p", "escape"}
            if can_place(self.task) and self.task.placement_key in taken:
                raise SessionError(f"condition {condition.id}: its keys include {self.task.placement_key!r}, the key "
                                   f"that places the {self.task.name} task's object")
            if condition.interface == "gesture" and self.options.recogniser is None:
                raise InputUnavailable(f"condition {condition.id} takes gestures (interface = 'gesture'): start the "
                                       "session with a recogniser, such as the webcam (--camera 0)")

    def condition_text(self, condition: ConditionBase) -> str:
        """The condition's instructions and its keys, for a screen."""
        lines = [f"## {condition.label}"]
        if condition.instructions:
            lines.append(condition.instructions)
        if condition.kind.signal is not None:
            lines += ["", "Keys:"] + [f"- {line}" for line in self.keymap(condition).legend()]
            if condition.kind.signal == "demonstration":
                lines += ["- the mouse, its button held: draw (ENTER when done, BACKSPACE to start again)"]
            if can_place(self.task):
                lines += [f"- {line}" for line in placing.legend(self.task)]
            lines += ["- P: pause, Esc: stop the session"]
        return "\n".join(lines)

    def keymap(self, condition: ConditionBase) -> InputMap:
        return condition_keymap(condition, self.task)

    def stage_screen(self, condition: ConditionBase, stage, position: int, s: int) -> None:
        where = f"{position + 1}/{len(self.order)}"
        if stage.kind == "instructions":
            text = (stage.text + "\n\n" if stage.text else "") + self.condition_text(condition)
            self.screen("instructions", text, condition.id)
        elif stage.kind == "demo":
            text = stage.text or (f"# How it is done\nWatch the task performed well for {stage.seconds:g} seconds.")
            self.screen("demo", text, condition.id, footer="Press SPACE to start the demonstration")
            self.demo(stage.seconds, s, condition, where)
        elif stage.kind == "break":
            self.screen("break", stage.text or "# Break\nRest for a moment.", condition.id, seconds=stage.seconds)

    # Screens.

    def screen(self, screen: str, text: str, condition: str | None = None, footer: str = "Press SPACE to continue",
               seconds: float = 0.0, keys: tuple[str, ...] = ("space",)) -> None:
        """Show text until SPACE (not before ``seconds`` have passed, shown as a countdown)."""
        place = Place(screen, condition)
        ends = self.options.timer() + (seconds if self.options.pace else 0.0)
        while True:
            left = ends - self.options.timer()
            shown = footer if left <= 0 else f"{math.ceil(left)} s"
            self.window.show_text(text, shown)
            for key in self.screen_keys(place):
                if key in keys and left <= 0:
                    return
            self.options.sleep(1 / SCREEN_FPS)

    def screen_keys(self, place: Place, clicks: list[placing.Request] | None = None) -> list[str]:
        """Keys pressed on a screen; handles closing the window and Esc. Left clicks are added to
        ``clicks`` when it is given."""
        if self.options.driver is not None:
            self.options.driver(place)
        keys = []
        for event in pygame.event.get():
            if event.type == pygame.QUIT:
                raise SessionAborted("the window was closed")
            if clicks is not None and event.type == pygame.MOUSEBUTTONDOWN and event.button == 1:
                clicks.append(placing.Request(self.time.now(), "mouse", tuple(event.pos)))
            if event.type == pygame.KEYDOWN:
                name = pygame.key.name(event.key)
                if name == "escape" and place.screen not in ("confirm-abort", "end"):
                    self.confirm_abort(place)
                else:
                    keys.append(name)
        return keys

    def confirm_abort(self, place: Place) -> None:
        """Ask before aborting; returns when the answer is no."""
        ask = Place("confirm-abort", place.condition, place.stage, place.run, place.episode, place.step, place.batch)
        while True:
            self.window.show_text("# Stop the session?\nEvery completed episode is kept; the one in progress is not.",
                                  "Y: stop the session    N or Esc: continue")
            keys = self.screen_keys(ask)
            if "y" in keys:
                raise SessionAborted("stopped with Esc")
            if "n" in keys or "escape" in keys:
                return
            self.options.sleep(1 / SCREEN_FPS)

    def pause(self, place: Place, draw: Callable[[str], None]) -> None:
        """Hold until P; key releases during the pause are put back for the next step."""
        self.clock.pause()
        paused = Place("pause", place.condition, place.stage, place.run, place.episode, place.step, place.batch)
        releases = []
        while True:
            draw("Paused: press P to continue")
            if self.options.driver is not None:
                self.options.driver(paused)
            for event in pygame.event.get():
                if event.type == pygame.QUIT:
                    raise SessionAborted("the window was closed")
                if event.type == pygame.KEYUP:
                    releases.append(event)
                elif event.type == pygame.KEYDOWN and pygame.key.name(event.key) == "escape":
                    self.confirm_abort(paused)
                elif event.type == pygame.KEYDOWN and pygame.key.name(event.key) == "p":
                    for release in releases:
                        pygame.event.post(release)
                    self.clock.resume()
                    return
            self.options.sleep(1 / SCREEN_FPS)

    def controls(self, place: Place, draw: Callable[[str], None]) -> None:
        for control in self.input.take_controls():
            if control == "close":
                raise SessionAborted("the window was closed")
            if control == "abort":
                self.clock.pause()
                self.confirm_abort(place)
                self.clock.resume()
            elif control == "pause":
                self.pause(place, draw)

    # The demo.

    def demo(self, seconds: float, stage_index: int, condition: ConditionBase, where: str) -> None:
        """The oracle performs the task for ``seconds`` of wall-clock time, restarting when an episode ends."""
        task = self.task
        key = (self.index, self.protocol.conditions.index(condition), stage_index, 0, self.number - 1)
        rng = np.random.default_rng(np.random.SeedSequence(self.protocol.study.seed, spawn_key=key))
        status = Status("demonstration", condition.label, where)
        shown = world(task, 1)
        shown.reset(0, rng)
        steps = 0
        draw = lambda note="": self.window.show_task(task, shown.states[0], status, None, self.time.now(), note)  # noqa: E731
        self.clock.start()
        try:
            for k in range(math.ceil(seconds / self.period)):
                self.clock.tick()
                place = Place("demo", condition.id, "demo", step=k)
                if self.options.driver is not None:
                    self.options.driver(place)
                self.input.poll(k)
                self.controls(place, draw)
                _, terminal = shown.step(task.oracle(shown.observe()))
                steps += 1
                if terminal[0] or steps >= task.max_steps:
                    shown.reset(0, rng)
                    steps = 0
                status.seconds = steps * task.dt
                self.frame(draw)
        finally:
            shown.close()

    def frame(self, draw: Callable[[], None]) -> None:
        """Draw the window if a frame is due, the drawing's time given to the clock."""
        if self.clock.frame_due():
            started = self.options.timer()
            draw()
            self.clock.drawn(started)

    # Runs and episodes.

    def play_run(self, job: SessionJob, run_id: int, done: int, jobs: list[SessionJob], ids: dict) -> None:
        if done >= job.episodes:
            return
        condition = self.protocol.conditions[job.condition_index]
        if job.evaluates is not None:
            self.evaluate(job, run_id, done)
            return
        if job.stage == "demonstration":
            self.demonstrate(job, run_id, done, [ids[j.spawn_key] for j in jobs
                                                 if j.stage == "demonstration" and j.position < job.position])
            return
        if condition.kind.signal == "demonstration":
            self.watch_and_demonstrate(job, run_id, done)
            return
        source = LiveSource(self.keymap(condition), self.input, self.options.recogniser, self.options.min_confidence)
        batch = build_batch(self.protocol, [job], [run_id], source=source)
        try:
            resume_recorded(batch, [job], self.store, self.store.run_ids(), {run_id: done})
            self.play_episodes(batch, job, source, condition)
        finally:
            batch.close()

    def demonstrate(self, job: SessionJob, run_id: int, done: int, earlier: list[int]) -> None:
        """The demonstration stage's episodes: each a drawing of the reference, or, where an earlier
        condition of this participant has that demonstration recorded, the same drawing again (the
        same demonstrations in every condition, as simulated); each drawn path is written by the arm
        and committed with the drawing's events."""
        shown = self.protocol.demonstrated_task()
        source = DrawnDemonstrations(shown.max_steps, shown.action_dim)
        batch = build_batch(self.protocol, [job], [run_id], source=source)
        try:
            for episode in range(done, job.episodes):
                events = self.earlier_drawing(earlier, episode) or self.draw(shown, job, episode)
                self.commit_drawn(batch, source, shown, episode, events)
        finally:
            batch.close()

    def watch_and_demonstrate(self, job: SessionJob, run_id: int, done: int) -> None:
        """A condition of more demonstrations (the imitation learner): in each episode the
        participant watches the arm perform the policy fitted so far, at the task's pace, then
        draws the path once more; the arm then performs the episode for the record, unpaced (the
        same movement: the policy is unchanged until the episode's end), and the learner fits the
        new drawing with the others. Replays rebuild each episode from its drawing's events."""
        task, condition = self.task, self.protocol.conditions[job.condition_index]
        source = DrawnDemonstrations(task.max_steps, task.action_dim)
        batch = build_batch(self.protocol, [job], [run_id], source=source)
        status = Status(job.stage, condition.label, f"{job.position + 1}/{len(self.order)}",
                        f"{job.run + 1}/{self.protocol.stages[job.stage_index].runs}")
        try:
            resume_recorded(batch, [job], self.store, self.store.run_ids(), {run_id: done})
            for episode in range(done, job.episodes):
                status.episode = f"{episode + 1}/{job.episodes}"
                self.watch(batch, status, Place("episode", condition.id, job.stage, job.run, episode))
                self.commit_drawn(batch, source, task, episode, self.draw(task, job, episode))
        finally:
            batch.close()

    def commit_drawn(self, batch: Batch, source: DrawnDemonstrations, task, episode: int,
                     events: list[InputEvent]) -> None:
        """Run the batch's episode with the path the drawing ``events`` give (of ``task``),
        unpaced, at once, and commit it with the events."""
        source.drawn[episode] = path_of(events, task.max_steps, task.from_pixels)
        batch.episode[0] = episode
        batch.start_episode(0)
        while not batch.step()[0]:
            pass
        self.store.commit([replace(batch.record(0), events=events)])
        self.committed += 1

    def watch(self, batch: Batch, status: Status, place: Place) -> None:
        """After SPACE, the run's present policy performs one episode at the task's pace, in a world
        of its own started as the run's next episode will be (from a copy of its generator), so
        that watching changes nothing of the run."""
        task = self.task
        self.screen("start-episode", f"# Watch\nThe arm performs what it has learned so far (episode {status.episode});"
                    f" then show it the {task.demonstrated} once more.", place.condition,
                    footer="Press SPACE to watch")
        shown = world(task, 1)
        shown.reset(0, copy.deepcopy(batch.generators[0]))
        status.seconds = 0.0
        draw = lambda note="": self.window.show_task(task, shown.states[0], status, None, self.time.now(), note)  # noqa: E731
        self.clock.start()
        try:
            for k in range(task.max_steps):
                self.clock.tick()
                here = replace(place, step=k)
                if self.options.driver is not None:
                    self.options.driver(here)
                self.input.poll(k)
                self.controls(here, draw)
                _, terminal = shown.step(batch.learner.act(shown.observe()))
                status.seconds = (k + 1) * task.dt
                if terminal[0]:
                    break
                self.frame(draw)
        finally:
            shown.close()

    def earlier_drawing(self, earlier: list[int], episode: int) -> list[InputEvent] | None:
        """The drawing of this demonstration recorded in an earlier condition, if there is one."""
        for run_id in earlier:
            events = self.store.run_events(run_id).get(episode)
            if events:
                return events
        return None

    def draw(self, task, job: SessionJob, episode: int) -> list[InputEvent]:
        """One drawing of the task's reference, until it is long enough to be a path."""
        size = self.window.surface.get_size()
        reference = task.to_pixels(task.reference, size)
        prompt = f"# Draw the blue {task.demonstrated} ({episode + 1} of {job.episodes})"
        place = Place("drawing", self.protocol.conditions[job.condition_index].id, job.stage, job.run, episode,
                      path=reference)
        while True:
            drawing = record_drawing(self.window, self.time, prompt, reference,
                                     driver=None if self.options.driver is None else lambda: self.options.driver(place),
                                     sleep=self.options.sleep)
            events = drawing_events(drawing, size)
            if path_of(events, task.max_steps, task.from_pixels) is not None:
                return events
            prompt = (f"# Draw the blue {task.demonstrated} ({episode + 1} of {job.episodes})\n"
                      "That was too short: draw it whole.")

    def play_episodes(self, batch: Batch, job: SessionJob, source: LiveSource, condition: ConditionBase) -> None:
        stage = self.protocol.stages[job.stage_index]
        status = Status(job.stage, condition.label, f"{job.position + 1}/{len(self.order)}",
                        f"{job.run + 1}/{stage.runs}")
        while batch.episode[0] < job.episodes:
            episode = int(batch.episode[0])
            status.episode = f"{episode + 1}/{job.episodes}"
            if condition.advised_episodes is not None and episode >= condition.advised_episodes:
                status.episode += ": advice is over, the agent learns alone"
            record = self.play_episode(batch, source, status, Place("episode", condition.id, job.stage, job.run, episode))
            self.store.commit([record])
            self.committed += 1
            batch.episode[0] += 1

    def play_episode(self, batch: Batch, source: LiveSource, status: Status, place: Place) -> EpisodeRecord:
        """Wait for SPACE, then step the episode in real time; returns its record (not yet committed)."""
        task, window = batch.task, self.window
        batch.start_episode(0)
        feedback = FeedbackDisplay.of(batch.signal_kind, task)
        status.seconds = 0.0

        def draw(note: str = "") -> None:
            window.show_task(task, batch.world.states[0], status, feedback, self.time.now(), note)

        movable = can_place(task)
        start = Place("start-episode", place.condition, place.stage, place.run, place.episode, 0, batch)
        while True:
            clicks: list[placing.Request] = []
            keys = self.screen_keys(start, clicks if movable else None)
            if movable:
                pressed = [placing.Request(self.time.now(), "keyboard") for k in keys if k == task.placement_key]
                self.place(batch, source, clicks + pressed, 0)
            if "space" in keys:
                break
            draw(f"Press SPACE to start episode {status.episode}")
            self.options.sleep(1 / SCREEN_FPS)
        self.input.placing = task.placement_key if movable else None
        try:
            with no_collection():
                self.clock.start()
                while True:
                    self.clock.tick()
                    step = int(batch.steps[0])
                    here = Place("episode", place.condition, place.stage, place.run, place.episode, step, batch)
                    if self.options.driver is not None:
                        self.options.driver(here)
                    if movable:  # what was clicked or pressed during the last step
                        self.place(batch, source, self.input.take_placements(), step)
                    ended = batch.step()[0]
                    status.seconds = (step + 1) * task.dt
                    feedback.update(source.last, self.time.now())
                    if self.input.controls:
                        self.controls(here, draw)
                    if ended:
                        break
                    self.frame(draw)
        finally:
            self.input.placing = None
            self.input.take_placements()
        record = batch.record(0)
        record.events = source.take_events()
        record.timing = self.clock.timing()
        where = f"{self.label} {place.condition} {place.stage} run {place.run + 1} episode {place.episode + 1}"
        warning = timing_warning(record.timing, record.length, where, self.clock.tolerance)
        if warning and self.options.pace:
            self.options.log(warning)
        return record

    def place(self, batch: Batch, source: LiveSource, requests: list[placing.Request], step: int) -> None:
        """Apply the placements requested, in order, before ``step``, and record them."""
        view, (left, top) = self.window.view.get_size(), self.window.view.get_abs_offset()
        for request in requests:
            if request.pixel is not None:  # window pixels to the view's
                request = placing.Request(request.time, request.device, (request.pixel[0] - left, request.pixel[1] - top))
            event = placing.placement_event(batch.task, batch.world.states, request, view, step)
            if event is not None:
                batch.world.states = placing.apply(batch.task, batch.world.states, [event])
                source.record([event])

    def evaluate(self, job: SessionJob, run_id: int, done: int) -> None:
        """An evaluation run: the taught policy, frozen, without the participant and without pacing."""
        batch = build_batch(self.protocol, [job], [run_id])
        resume_recorded(batch, [job], self.store, self.store.run_ids(), {run_id: done})
        self.window.show_text("# One moment\nYour agent is being evaluated.")
        self.screen_keys(Place("evaluation", job.condition, job.stage, job.run))

        def commit(records: list[EpisodeRecord]) -> None:
            self.store.commit(records)
            self.committed += len(records)

        try:
            batch.run(commit)
        finally:
            batch.close()
