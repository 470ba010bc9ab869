"""The one zip writer of the build: FMUs (FMI 2.0 and 3.0), the SSP files, and every archive a
tool or test packs again.

An archive is reproducible from its entries alone: the given order, a fixed date
(2020-01-01, also provenance.FALLBACK) and mode (0644) on every member, deflated. So two builds
of the same inputs write the same bytes, wherever and whenever they run.
"""

from __future__ import annotations

import os
import zipfile
from pathlib import Path

DATE = (2020, 1, 1, 0, 0, 0)
MODE = 0o644


def write_zip(path: Path | str, entries: list[tuple[str, bytes]]) -> Path:
    """Write (member name, bytes) entries to `path`, in that order. The archive appears whole or
    not at all: it is written beside `path` and renamed onto it (under a name of this process's
    own: processes that write the same archive at once, as parallel test workers do, each rename
    a whole one)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in entries:
            info = zipfile.ZipInfo(name, date_time=DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = MODE << 16
            z.writestr(info, data)
    tmp.replace(path)
    return path


def read_entries(path: Path | str) -> list[tuple[str, bytes]]:
    """The (member name, bytes) entries of an archive, in its order: to pack it again, changed."""
    with zipfile.ZipFile(path) as z:
        return [(name, z.read(name)) for name in z.namelist()]


def folder_entries(folder: Path | str) -> list[tuple[str, bytes]]:
    """The files below `folder` as entries (POSIX member names, sorted): to pack an extracted
    archive again."""
    folder = Path(folder)
    return [(p.relative_to(folder).as_posix(), p.read_bytes()) for p in sorted(folder.rglob("*")) if p.is_file()]
