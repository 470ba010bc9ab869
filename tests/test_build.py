"""build.py fails loudly, with a message that says what is missing, before it writes anything."""

from __future__ import annotations

import os
import subprocess
import sys

from conftest import ROOT


def run_build(**env):
    return subprocess.run([sys.executable, str(ROOT / "build.py")], capture_output=True, text=True,
                          env={**os.environ, **env}, cwd=ROOT)


def test_missing_compiler_is_named(fmu_path):
    before = fmu_path.stat().st_mtime_ns
    done = run_build(CC="no-such-compiler")
    assert done.returncode == 1
    assert "C compiler 'no-such-compiler' not found" in done.stderr
    assert "build-essential" in done.stderr          # and how to get one
    assert fmu_path.stat().st_mtime_ns == before     # nothing was rewritten


def test_broken_compiler_stops_the_build(tmp_path, fmu_path):
    fake = tmp_path / "cc"
    fake.write_text("#!/bin/sh\necho 'fake compiler: refusing' >&2\nexit 3\n")
    fake.chmod(0o755)
    before = fmu_path.read_bytes()
    done = run_build(CC=str(fake))
    assert done.returncode == 1
    assert "command failed with exit code 3" in done.stderr
    assert fmu_path.read_bytes() == before           # the packaged FMU is untouched
