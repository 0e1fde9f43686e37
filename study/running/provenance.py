"""What produced a study file: the protocol, the code and the software around it."""

from __future__ import annotations

import hashlib
import importlib.metadata
import json
import platform
import subprocess
from datetime import datetime, timezone
from pathlib import Path

from study.protocol.files import ProtocolFile

PACKAGES = ("numpy", "scipy", "pandas", "pydantic", "gymnasium")


def package_version() -> str:
    try:
        return importlib.metadata.version("coach-study")
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def git_commit(where: Path = Path(__file__).parent) -> str:
    """The commit the code was run from, marked ``-dirty`` with uncommitted changes; or ``none``."""
    def git(*args: str) -> str:
        return subprocess.run(["git", "-C", str(where), *args], capture_output=True, text=True,
                              check=True, timeout=10).stdout.strip()
    try:
        commit = git("rev-parse", "HEAD")
        return commit + ("-dirty" if git("status", "--porcelain", "--untracked-files=no") else "")
    except (OSError, subprocess.SubprocessError):
        return "none"


def protocol_sha256(protocol_text: str) -> str:
    return hashlib.sha256(protocol_text.encode()).hexdigest()


def provenance(protocol_file: ProtocolFile, participants: int, scale: str = "full") -> dict[str, str]:
    """Key/value provenance for the study file's ``meta`` table."""
    meta = {
        "scale": scale,
        "protocol_path": protocol_file.source,
        "protocol_text": protocol_file.text,
        "protocol_sha256": protocol_sha256(protocol_file.text),
        "study_seed": str(protocol_file.protocol.study.seed),
        "participants": str(participants),
        "seed_scheme": "numpy SeedSequence(study_seed, spawn_key=(participant, condition, stage, run))",
        "coach_study_version": package_version(),
        "git_commit": git_commit(),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    }
    if protocol_file.files:
        meta["protocol_files"] = json.dumps(dict(protocol_file.files), sort_keys=True)
        meta["seed_scheme"] += ("; a participant's parameter drawn from a population: spawn_key=(2**32 - 1, "
                                "participant, role (0 teacher, 1 operator), CRC-32 of the parameter's name)")
    for name in PACKAGES:
        meta[f"{name}_version"] = importlib.metadata.version(name)
    return meta
