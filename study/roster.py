"""The participants roster, BIDS style: ``participants/participants.tsv`` and its JSON sidecar.

The roster holds one row per person who takes part: a participant ID (``sub-01``) and their
demographics, never their name. ``participants.tsv`` is tab-separated with the columns
:data:`COLUMNS`; ``participants.json`` describes each column (``LongName``, ``Description``,
``Units`` or ``Levels``, as BIDS asks). The experimenter adds rows with ``study participants
add``; each addition rewrites the file atomically (a temporary file in the same folder, then
``os.replace``), so a failed write leaves the roster as it was.

IDs beginning ``sub-sim`` are kept for simulated participants (:func:`study.protocol.plan.participant_label`),
so that a study file never mixes a person with a simulated participant of the same ID.

Example
-------
>>> roster = Roster.load(folder)                                  # doctest: +SKIP
>>> roster.add("sub-03", age=27, occupation="student", group="A")  # doctest: +SKIP
"""

from __future__ import annotations

import difflib
import json
import re
from dataclasses import astuple, dataclass, replace
from pathlib import Path

import pandas as pd

from study.errors import StudyError
from study.filesystem import Lock, write_atomically

COLUMNS = ("participant_id", "age", "occupation", "group")
HEADER = "\t".join(COLUMNS) + "\n"
ID_PATTERN = re.compile(r"\Asub-[A-Za-z0-9]+\Z")  # \Z: "$" would let a trailing newline in
SIMULATED_PREFIX = "sub-sim"
AGE_RANGE = (5, 120)  # years; anything outside is a typing slip
#: The roster's lock file, beside participants.tsv: adds from several processes take turns.
LOCK_NAME = ".participants.lock"
GROUP_PATTERN = re.compile(r"\A[A-Za-z0-9][A-Za-z0-9_-]{0,31}\Z")
OCCUPATION_LENGTH = 64  # characters

#: The sidecar written beside a new roster; an existing one is never rewritten.
SIDECAR = {
    "participant_id": {
        "LongName": "Participant ID",
        "Description": "Unique label of the participant, sub-<label> with a label of letters and digits. "
                       "It is not the participant's name, and no file of the study holds names.",
    },
    "age": {
        "LongName": "Age",
        "Description": "Age of the participant on the day they joined the study, in whole years.",
        "Units": "year",
    },
    "occupation": {
        "LongName": "Occupation",
        "Description": "What the participant does, in their own words (student, engineer, ...).",
    },
    "group": {
        "LongName": "Group",
        "Description": "Short label of the participant's group in the study design (e.g. A, B, control); "
                       "the protocol says what each group means.",
    },
}


class RosterError(StudyError, ValueError):
    """A roster that cannot be read, or a participant that cannot be added or found."""


@dataclass(frozen=True)
class Participant:
    """One row of the roster.

    Attributes
    ----------
    participant_id : str
        ``sub-<label>``, the label letters and digits.
    age : int
        Whole years.
    occupation : str
    group : str
        A short label of the study design.
    line : int
        Where the row is in ``participants.tsv``, counting the header as line 1.
    """

    participant_id: str
    age: int
    occupation: str
    group: str
    line: int = 0

    def describe(self) -> str:
        return f"age {self.age}, occupation {self.occupation}, group {self.group}"


class Roster:
    """The participants of a study folder. Read it with :meth:`load`, add to it with :meth:`add`."""

    def __init__(self, folder: Path, participants: list[Participant]):
        self.folder = folder
        self.participants = participants

    @property
    def path(self) -> Path:
        return self.folder / "participants.tsv"

    @property
    def sidecar(self) -> Path:
        return self.folder / "participants.json"

    @classmethod
    def load(cls, folder: str | Path = Path("participants")) -> Roster:
        """The roster in ``folder``; an empty one if the folder has no ``participants.tsv`` yet."""
        folder = Path(folder)
        path = folder / "participants.tsv"
        if not path.exists():
            return cls(folder, [])
        return cls(folder, parse(_read(path), path))

    def rows(self) -> list[Participant]:
        return list(self.participants)

    def frame(self) -> pd.DataFrame:
        """One row per participant: the columns :data:`COLUMNS`, age as integers."""
        return pd.DataFrame([astuple(p)[:len(COLUMNS)] for p in self.participants], columns=list(COLUMNS))

    def ids(self) -> list[str]:
        return [p.participant_id for p in self.participants]

    def get(self, participant_id: str) -> Participant:
        for p in self.participants:
            if p.participant_id == participant_id:
                return p
        raise RosterError(f"{participant_id} is not in {self.path}; {_suggest(participant_id, self.ids())}")

    def add(self, participant_id: str, age: int, occupation: str, group: str) -> Participant:
        """Validate a participant and append them to ``participants.tsv`` atomically.

        The file is read again just before writing, under the roster's lock, so rows added by
        another process since :meth:`load`, or at the same moment, are kept. The sidecar is
        written only when the folder has none.
        """
        check_id(participant_id)
        row = Participant(participant_id, check_age(age), check_occupation(occupation), check_group(group))
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            lock = Lock(self.folder / LOCK_NAME)
            lock.acquire_waiting()
        except OSError as err:
            raise RosterError(f"could not write in {self.folder}: {err.strerror or err}") from None
        try:  # read, check and replace under the lock, so that concurrent adds all land
            text = _read(self.path) if self.path.exists() else HEADER
            current = parse(text, self.path)
            for p in current:
                if p.participant_id == participant_id:
                    raise RosterError(f"{participant_id} is already in {self.path} (added on line {p.line}: "
                                      f"{p.describe()}); choose another ID")
            if not text.endswith("\n"):
                text += "\n"
            row = replace(row, line=text.count("\n") + 1)
            if not self.sidecar.exists():
                _write_atomically(self.sidecar, sidecar_text())
            _write_atomically(self.path, text + "\t".join(str(v) for v in astuple(row)[:len(COLUMNS)]) + "\n")
        finally:
            lock.release()
        self.participants = current + [row]
        return row


def sidecar_text() -> str:
    """The ``participants.json`` of a new roster."""
    return json.dumps(SIDECAR, indent=2, ensure_ascii=False) + "\n"


def _read(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8-sig")  # a spreadsheet may have added a BOM
    except (OSError, UnicodeDecodeError) as err:
        raise RosterError(f"{path}: cannot be read ({err})") from None


def parse(text: str, path: Path) -> list[Participant]:
    """The rows of a ``participants.tsv``; a malformed line raises RosterError naming it."""
    lines = text.split("\n")
    if not lines or lines[0].rstrip("\r") != HEADER.rstrip("\n"):
        found = repr(lines[0]) if text else "an empty file"
        raise RosterError(f"{path}, line 1: expected the header {HEADER.rstrip()!r} (tab-separated), found {found}")
    rows: list[Participant] = []
    seen: dict[str, int] = {}
    for number, line in enumerate(lines[1:], start=2):
        line = line.rstrip("\r")
        if not line.strip():
            continue
        fields = line.split("\t")
        if len(fields) != len(COLUMNS):
            raise RosterError(f"{path}, line {number}: expected {len(COLUMNS)} tab-separated fields "
                              f"({', '.join(COLUMNS)}), found {len(fields)}: {line!r}")
        participant_id, age, occupation, group = fields
        try:
            check_id(participant_id)
            row = Participant(participant_id, check_age(age), check_occupation(occupation), check_group(group), number)
        except RosterError as err:
            raise RosterError(f"{path}, line {number}: {err}") from None
        if participant_id in seen:
            raise RosterError(f"{path}, line {number}: {participant_id} is already on line {seen[participant_id]}")
        seen[participant_id] = number
        rows.append(row)
    return rows


def check_id(participant_id: str) -> str:
    """``participant_id`` if it is ``sub-<letters and digits>``; else RosterError saying what is wrong."""
    if ID_PATTERN.match(participant_id):
        if participant_id.lower().startswith(SIMULATED_PREFIX):
            raise RosterError(f"participant IDs beginning {SIMULATED_PREFIX!r} are kept for simulated "
                              f"participants: choose another than {participant_id!r}")
        return participant_id
    raise RosterError(f"participant IDs look like sub-01: {participant_id!r} has {_id_problem(participant_id)}")


def _id_problem(text: str) -> str:
    if text.lower().startswith("sub-") and not text.startswith("sub-"):
        return f"{text[:4]!r} where 'sub-' belongs"
    if text.startswith("sub") and not text.startswith("sub-"):
        return "no '-' after 'sub'" if text[3:4].isalnum() or not text[3:] else f"{text[3]!r} after 'sub' instead of '-'"
    if not text.startswith("sub-"):
        return "no 'sub-' at its start"
    label = text[4:]
    if not label:
        return "no label after 'sub-'"
    bad = sorted({c for c in label if not (c.isascii() and c.isalnum())})
    return f"{', '.join(repr(c) for c in bad)} in its label, which holds only letters and digits"


def check_age(age: int | str) -> int:
    low, high = AGE_RANGE
    text = str(age).strip()
    years = int(text) if re.fullmatch(r"[0-9]{1,3}", text) else None
    if years is None or not low <= years <= high:
        raise RosterError(f"age must be a whole number of years from {low} to {high}, got {age!r}")
    return years


def check_occupation(occupation: str) -> str:
    text = occupation.strip()
    if not text or len(text) > OCCUPATION_LENGTH or not text.isprintable():
        raise RosterError(f"occupation must be 1 to {OCCUPATION_LENGTH} characters on one line without tabs, "
                          f"got {occupation!r}")
    return text


def check_group(group: str) -> str:
    if not GROUP_PATTERN.match(group):
        raise RosterError(f"group must be a short label (letters, digits, '-' or '_', at most 32), got {group!r}")
    return group


def _suggest(word: str, ids: list[str]) -> str:
    if not ids:
        return "the roster is empty; add participants with: study participants add"
    close = difflib.get_close_matches(word, ids, n=5, cutoff=0.6)
    if close:
        return f"close matches: {', '.join(close)}"
    shown = ", ".join(ids[:10]) + (f" and {len(ids) - 10} more" if len(ids) > 10 else "")
    return f"it holds {shown}"


def _write_atomically(path: Path, text: str) -> None:
    """:func:`study.filesystem.write_atomically`, its failure as a RosterError (the file is unchanged)."""
    try:
        write_atomically(path, text)
    except OSError as err:
        raise RosterError(f"could not write {path}: {err.strerror or err}; it is unchanged") from None
