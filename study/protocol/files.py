"""Protocol files: reading and validating one, and finding the shipped ones.

A :class:`ProtocolFile` is a protocol as read: its exact text, where it came from, the texts of
the population and profile files it names (:mod:`study.protocol.populations`), and the protocol
those texts describe, validated when the file is made. Whatever runs from it (a simulation, a
live session) records those texts, so a study file's provenance can only describe the protocol
that ran.
"""

from __future__ import annotations

import re
import sys
import sysconfig
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from pydantic import ValidationError

from study.errors import StudyError
from study.participants.population import PopulationError
from study.protocol.limits import MAX_FILE_BYTES
from study.protocol.messages import describe, follows_from, plain, written_here
from study.protocol.populations import Named, named_files, resolve
from study.protocol.schema import Protocol


class ProtocolError(StudyError, ValueError):
    """A protocol file that cannot be used; ``str()`` lists every problem, one per line."""


@dataclass(frozen=True)
class ProtocolFile:
    """A protocol's text, where it came from, and the protocol it describes.

    Attributes
    ----------
    text : str
        The file's exact text, as recorded in a study file.
    source : str
        Where it came from (a path), for messages and provenance.
    claim_metrics : mapping, optional
        The claim metrics to check the claims against (:func:`parse`).
    files : mapping of str to str
        The text of each population or profile file the protocol names, by the name it gives.
    protocol : Protocol
        ``text`` validated; a text that is not a valid protocol raises :class:`ProtocolError`.
    populations : mapping
        What each condition's simulated participants draw their models from, by (condition id,
        role): :class:`~study.protocol.populations.Named`; a file that is not given, or not a
        valid population or profile, raises :class:`ProtocolError`.
    """

    text: str
    source: str = "<protocol>"
    claim_metrics: Mapping | None = field(default=None, repr=False, compare=False)
    files: Mapping[str, str] = field(default_factory=dict)
    protocol: Protocol = field(init=False, repr=False, compare=False)
    populations: Mapping[tuple[str, str], Named] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        protocol = parse(self.text, self.source, self.claim_metrics)
        try:
            populations = resolve(protocol, tomllib.loads(self.text), self.files)
        except PopulationError as err:
            raise ProtocolError(f"{self.source}: {err}") from None
        object.__setattr__(self, "protocol", protocol)
        object.__setattr__(self, "populations", populations)


def load(path: str | Path, claim_metrics: Mapping | None = None) -> ProtocolFile:
    """Read and validate a protocol file (its claims against ``claim_metrics``, see :func:`parse`)."""
    path = Path(path)
    try:
        if path.is_dir():
            raise ProtocolError(f"{path} is a folder, not a protocol file")
        with open(path, "rb") as file:
            raw = file.read(MAX_FILE_BYTES + 1)
    except OSError as err:
        raise ProtocolError(f"{path}: cannot read the protocol: {err.strerror or err}") from None
    text = decode(raw, path)
    return ProtocolFile(text, str(path), claim_metrics, read_named(parse(text, str(path), claim_metrics), path))


def read_named(protocol: Protocol, path: Path) -> dict[str, str]:
    """The texts of the population and profile files the protocol at ``path`` names, each read
    from the protocol's folder; a file that cannot be read is one line naming the key."""
    texts = {}
    for name, key in named_files(protocol).items():
        where = path.parent / name
        try:
            if where.is_dir():
                raise ProtocolError(f"{path}: {key}: {where} is a folder, not a {key.rsplit('.', 1)[1]} file")
            with open(where, "rb") as file:
                raw = file.read(MAX_FILE_BYTES + 1)
        except OSError as err:
            raise ProtocolError(f"{path}: {key}: {where}: cannot read it: {err.strerror or err}") from None
        try:
            texts[name] = decode(raw, where, key.rsplit(".", 1)[1])
        except ProtocolError as err:
            raise ProtocolError(f"{path}: {key}: {err}") from None
    return texts


def _where(text: str, value: str) -> str:
    """``line N, key K: `` of the first line whose value matches the regular expression ``value``."""
    match = re.search(rf"^[ \t]*([^=\n]*?)[ \t]*=[ \t]*{value}", text, re.MULTILINE)
    if match is None:
        return ""
    return f"line {text.count(chr(10), 0, match.start()) + 1}, key {match.group(1).strip()}: "


def decode(raw: bytes, path: Path, what: str = "protocol") -> str:
    """A protocol file's text (or another TOML file's, ``what``): UTF-8 (a byte-order mark
    allowed), no binary, not too large."""
    if len(raw) > MAX_FILE_BYTES:
        raise ProtocolError(f"{path}: larger than a {what} file can be ({MAX_FILE_BYTES:,} bytes at most)")
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise ProtocolError(f"{path}: UTF-16 text; save the {what} as UTF-8")
    if b"\x00" in raw:
        raise ProtocolError(f"{path}: a binary file, not a {what} (a TOML text file)")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        line = raw[: err.start].count(b"\n") + 1
        raise ProtocolError(f"{path}: line {line}: not UTF-8 text (byte 0x{raw[err.start]:02x}); {what} files "
                            "are UTF-8 TOML") from None
    return text


def parse(text: str, source: str = "<protocol>", claim_metrics: Mapping | None = None) -> Protocol:
    """Validate protocol text; ``source`` names it in error messages.

    The claims' metrics belong to the reports (:data:`reports.claims.METRICS`), which the
    protocol does not import: a reader that judges claims, or checks a protocol for someone who
    will, gives them as ``claim_metrics`` (name -> an object with ``needs``, the fields a claim of
    that metric must give); without them a claim's metric is not checked.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ProtocolError(f"{source}: TOML syntax error: {err}") from None
    except ValueError:  # an integer of more digits than Python converts
        where = _where(text, r"[+-]?\d{%d,}" % sys.get_int_max_str_digits())
        raise ProtocolError(f"{source}: {where}a number of more than {sys.get_int_max_str_digits()} digits") from None
    except RecursionError:
        where = _where(text, r"(\[\s*){100,}")
        raise ProtocolError(f"{source}: {where}arrays nested too deeply for a protocol") from None
    if not data:
        raise ProtocolError(f"{source}: no tables; a protocol has at least [study], [task], [[conditions]], "
                            "[[stages]] and [participants]")
    try:
        return Protocol.model_validate(data, context={"claim_metrics": claim_metrics})
    except ValidationError as err:
        errors = [e for e in err.errors() if written_here(data, plain(e["loc"])) and not follows_from(data, e)]
        raise ProtocolError("\n".join(describe(source, e, data) for e in errors)) from None
    except RecursionError:
        raise ProtocolError(f"{source}: values nested too deeply to be a protocol") from None


def protocol_dirs() -> list[Path]:
    checkout = Path(__file__).resolve().parents[2] / "protocols"
    installed = [Path(sysconfig.get_path("data")), Path(sys.prefix)]
    return [checkout] + [p / "share" / "coach-study" / "protocols" for p in installed]


def protocol_file(name: str) -> Path:
    """A shipped protocol by file name."""
    for folder in protocol_dirs():
        if (folder / name).is_file():
            return folder / name
    searched = ", ".join(str(p) for p in protocol_dirs())
    raise FileNotFoundError(f"the shipped protocol {name} is not in {searched}; reinstall coach-study")
