"""Writing the pages: the templates, their filters, the provenance every page carries, and
writing a page whole or not at all."""

from __future__ import annotations

import importlib.metadata
import os
import platform
import shutil
import tempfile
from collections.abc import Callable
from datetime import datetime, timezone
from pathlib import Path

import jinja2

from reports.format import given, number, pvalue, share, shown
from study.errors import StudyError
from study.filesystem import write_atomically
from study.running.provenance import git_commit, package_version

TEMPLATES = jinja2.Environment(loader=jinja2.PackageLoader("reports", "templates"), autoescape=True,
                               undefined=jinja2.StrictUndefined)
TEMPLATES.filters |= {"number": number, "share": share, "pvalue": pvalue, "shown": shown, "given": given}
#: The packages whose versions decide a page's numbers and figures.
PAGE_PACKAGES = ("numpy", "scipy", "pandas", "statsmodels", "matplotlib", "jinja2")


class ReportError(StudyError, RuntimeError):
    """A report that cannot be written; the page that was there, if any, is unchanged."""


def check_folder(folder: Path) -> None:
    """Refuse a page's folder that is a file, before anything is written."""
    if folder.exists() and not folder.is_dir():
        raise ReportError(f"{folder} is a file, not a folder for the report; choose another --out")


def write_page(folder: Path, name: str, html: str) -> Path:
    """Write a page whole or not at all (:func:`study.filesystem.write_atomically`); returns its path."""
    check_folder(folder)
    page = folder / name
    try:
        folder.mkdir(parents=True, exist_ok=True)
        write_atomically(page, html)
    except OSError as err:
        kept = "the page that was there is unchanged" if page.exists() else "nothing was written"
        raise ReportError(f"could not write {page}: {err.strerror or err}; {kept}") from None
    return page


def write_page_with_files(folder: Path, name: str, make: Callable[[Path], str]) -> Path:
    """Write a page and the files it shows: ``make(staging)`` writes the files into a staging
    folder inside ``folder`` and returns the page, which is staged too; only when everything is
    written are the files, then the page, renamed into place. A full disk or a failure while
    writing leaves the page and files that were there unchanged. Returns the page's path."""
    check_folder(folder)
    page = folder / name
    staging = None
    try:
        folder.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(dir=folder, prefix=".staging-"))
        write_atomically(staging / name, make(staging))
        for staged in sorted(staging.rglob("*")):
            if staged.is_file() and staged.name != name:
                target = folder / staged.relative_to(staging)
                target.parent.mkdir(exist_ok=True)
                os.replace(staged, target)
        os.replace(staging / name, page)
    except OSError as err:
        kept = "the page that was there is unchanged" if page.exists() else "nothing was written"
        raise ReportError(f"could not write {page}: {err.strerror or err}; {kept}") from None
    finally:
        if staging is not None:
            shutil.rmtree(staging, ignore_errors=True)
    return page


def page_provenance(studies: list[dict[str, str]]) -> list[tuple[str, str]]:
    """What made a page: the code that built it, the software, and the commits and scales of the
    study files it reads (their ``meta``)."""
    rows = [("built", datetime.now(timezone.utc).isoformat(timespec="seconds")),
            ("coach-study", f"{package_version()}, commit {git_commit()}"),
            ("python", f"{platform.python_version()} on {platform.platform()}"),
            ("packages", ", ".join(f"{p} {importlib.metadata.version(p)}" for p in PAGE_PACKAGES))]
    for key, label in (("git_commit", "records made at commit"), ("scale", "records' scale")):
        values = sorted({meta[key] for meta in studies})
        if values:
            rows.append((label, ", ".join(values)))
    return rows
