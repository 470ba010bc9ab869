"""Rebuild only what changed: build.run's cache of compiler outputs.

A compile-and-link command ``cc ... -o OUT`` is skipped when OUT is still the file that the same
command made from the same inputs. The key of a command is the SHA-256 of

- the command itself (compiler, every flag, define, include directory, source and archive path,
  in order; so a flag or toolchain change is a new key);
- the compiler's ``--version`` text (a compiler upgrade, or mingw-w64 in place of gcc);
- the contents of every file the command names (sources, static archives such as CVODE's);
- the contents of every header under each ``-I`` directory that is not a system directory
  (the project's headers, the generated ``model_variables.[ch]`` tables, fmpy's FMI headers,
  the cross-built SUNDIALS headers).

It is kept beside the output (``.OUT.key``, with the output's own SHA-256), written after the
command succeeds and removed before it runs, so a failed or interrupted build never leaves a
key behind, and an output changed by hand is rebuilt. The C compilers used here are
deterministic, so reusing an output gives the bytes a recompilation would give; headers of the
system (libc, /usr/include/cvode of libsundials-dev) are not hashed: they change with the
toolchain (compiler version) and with SUNDIALS' archives (hashed), and ``build.py --clean``
removes every key.
"""

from __future__ import annotations

import hashlib
import json
import subprocess
from pathlib import Path

HEADER_SUFFIXES = (".h", ".hpp", ".inc", ".def")
SYSTEM_INCLUDE_DIRS = (Path("/usr/include"), Path("/usr/local/include"))

_versions: dict[str, str] = {}


def compiler_version(cc: str) -> str:
    """``cc --version`` (memoized); a compiler that cannot say gets a key of its own and then
    fails in the real command, with that command's error."""
    if cc not in _versions:
        try:
            done = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=30)
            _versions[cc] = f"{done.returncode}\n{done.stdout}"
        except (OSError, subprocess.SubprocessError) as e:
            _versions[cc] = f"unavailable: {e}"
    return _versions[cc]


def _file_digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _headers(directory: Path) -> list[Path]:
    if not directory.is_dir() or any(directory.resolve() == d for d in SYSTEM_INCLUDE_DIRS):
        return []
    return sorted(p for p in directory.rglob("*") if p.suffix in HEADER_SUFFIXES and p.is_file())


def output_of(cmd: list[str]) -> Path | None:
    """The ``-o`` argument of a compiler command, or None."""
    if "-o" in cmd[:-1]:
        return Path(cmd[cmd.index("-o") + 1])
    return None


def key(cmd: list[str], cwd: Path) -> str:
    out = output_of(cmd)
    h = hashlib.sha256()
    h.update(json.dumps(cmd).encode())
    h.update(compiler_version(cmd[0]).encode())
    for i, arg in enumerate(cmd[1:], start=1):
        if cmd[i - 1] == "-o":
            continue
        if arg.startswith("-I"):
            directory = cwd / arg[2:]
            for header in _headers(directory):
                h.update(f"\0H {header.relative_to(directory)} {_file_digest(header)}".encode())
            continue
        if arg.startswith("-"):
            continue
        path = cwd / arg
        if path.is_file() and path != out:
            h.update(f"\0F {arg} {_file_digest(path)}".encode())
    return h.hexdigest()


def key_file(out: Path) -> Path:
    return out.with_name(f".{out.name}.key")


def up_to_date(cmd: list[str], cwd: Path, digest: str) -> bool:
    """OUT exists, is what the command with this key wrote, and the key is unchanged."""
    out = output_of(cmd)
    if out is None:
        return False
    out = cwd / out
    stamp = key_file(out)
    if not (out.is_file() and stamp.is_file()):
        return False
    try:
        recorded = json.loads(stamp.read_text())
    except (OSError, ValueError):
        return False
    return recorded.get("key") == digest and recorded.get("output") == _file_digest(out)


def forget(cmd: list[str], cwd: Path) -> None:
    out = output_of(cmd)
    if out is not None:
        key_file(cwd / out).unlink(missing_ok=True)


def remember(cmd: list[str], cwd: Path, digest: str) -> None:
    out = output_of(cmd)
    if out is None or not (cwd / out).is_file():
        return
    out = cwd / out
    key_file(out).write_text(json.dumps({"key": digest, "output": _file_digest(out)}) + "\n")
