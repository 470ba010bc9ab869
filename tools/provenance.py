"""When and by what the packaged model descriptions were generated, reproducibly.

``generationDateAndTime`` is stamped into every packaged modelDescription.xml (FMI 2.0 by
build.write_fmu, FMI 3.0 by tools/fmi3_description.py) at packaging time, so the XML of the
repository carries none and is never edited per commit. The date is, in this order:

1. ``$SOURCE_DATE_EPOCH`` (seconds since 1970, UTC: the reproducible-builds convention);
2. the committer date of the last commit of this repository (``git log -1 --format=%ct``);
3. ``FALLBACK`` (a fixed date: no git, or not a git checkout, e.g. a source tarball).

None of them depends on the clock of the build, so two builds of one commit write the same bytes.
``generationTool`` is the model description's own (``CartPole build.py``).
"""

from __future__ import annotations

import os
import re
import subprocess
from datetime import datetime, timezone
from functools import lru_cache
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FALLBACK = 1577836800   # 2020-01-01T00:00:00Z, the date of every entry of the FMU archives
GENERATION_TOOL = "CartPole build.py"


def _git_commit_time(root: Path) -> int | None:
    """The last commit's committer time, when root is the top of a git checkout (not merely
    inside some other repository)."""
    try:
        top = subprocess.run(["git", "-C", str(root), "rev-parse", "--show-toplevel"], capture_output=True,
                             text=True, timeout=10)
        if top.returncode != 0 or Path(top.stdout.strip()).resolve() != root.resolve():
            return None
        log = subprocess.run(["git", "-C", str(root), "log", "-1", "--format=%ct"], capture_output=True,
                             text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    text = log.stdout.strip()
    return int(text) if log.returncode == 0 and text.isdigit() else None


@lru_cache(maxsize=None)
def generation_epoch(root: Path = ROOT) -> int:
    value = os.environ.get("SOURCE_DATE_EPOCH", "").strip()
    if value:
        if not value.isdigit():
            raise ValueError(f"SOURCE_DATE_EPOCH={value!r} is not a number of seconds")
        return int(value)
    commit = _git_commit_time(root)
    return FALLBACK if commit is None else commit


def generation_date(root: Path = ROOT) -> str:
    """xs:dateTime in UTC, e.g. 2026-12-17T09:13:03Z."""
    return datetime.fromtimestamp(generation_epoch(root), timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


_ROOT_TAG = re.compile(rb"<fmiModelDescription\b[^>]*>", re.S)


def stamp(xml: bytes, date: str | None = None) -> bytes:
    """The model description with generationDateAndTime set on its root element (replaced if
    present, else written after generationTool), generationTool added when missing; every other
    byte as it was."""
    date = date or generation_date()
    match = _ROOT_TAG.search(xml)
    if match is None:
        raise ValueError("no <fmiModelDescription> element")
    tag = match.group(0)
    if re.search(rb'\sgenerationTool="', tag) is None:
        tag = tag.replace(b"<fmiModelDescription", b'<fmiModelDescription generationTool="%s"'
                          % GENERATION_TOOL.encode(), 1)
    attribute = b'generationDateAndTime="%s"' % date.encode()
    if re.search(rb'\sgenerationDateAndTime="', tag):
        tag = re.sub(rb'generationDateAndTime="[^"]*"', attribute, tag)
    else:
        tool = re.search(rb'(\s+)generationTool="[^"]*"', tag)
        tag = tag[:tool.end()] + tool.group(1) + attribute + tag[tool.end():]
    return xml[:match.start()] + tag + xml[match.end():]
