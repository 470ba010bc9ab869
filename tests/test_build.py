"""build.py fails loudly, with a message that says what is missing, before it writes anything."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

import buildcache
from buildconfig import BuildError
from conftest import ROOT, build_module

# runs none of the build's C code: the sanitizer suite leaves it out (pyproject.toml's markers)
pytestmark = pytest.mark.python_only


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


# ---- rebuild only what changed (tools/buildcache.py, BuildConfig.run) ----

def _load_build():
    """The build's configuration: its run() is what these tests exercise."""
    return build_module().configure()


def _tiny_project(tmp_path):
    (tmp_path / "inc").mkdir()
    (tmp_path / "inc" / "answer.h").write_text("#define ANSWER 42\n")
    (tmp_path / "lib.c").write_text('#include "answer.h"\nint answer(void) { return ANSWER; }\n')
    out = tmp_path / "out" / "libanswer.so"
    out.parent.mkdir()
    return [f"-I{tmp_path / 'inc'}", str(tmp_path / "lib.c"), "-o", str(out)], out


def test_compile_is_reused_until_an_input_changes(tmp_path):
    build = _load_build()
    args, out = _tiny_project(tmp_path)
    cmd = ["cc", "-shared", "-fPIC", "-O2", *args]
    assert build.run(cmd) is True                      # first time: compiled
    first = out.read_bytes()
    assert build.run(cmd) is False                     # unchanged: reused
    assert out.read_bytes() == first
    assert build.run(["cc", "-shared", "-fPIC", "-O1", *args]) is True   # another flag
    assert build.run(["cc", "-shared", "-fPIC", "-O1", *args]) is False
    (tmp_path / "inc" / "answer.h").write_text("#define ANSWER 43\n")  # a header of an -I folder
    assert build.run(cmd) is True
    (tmp_path / "lib.c").write_text((tmp_path / "lib.c").read_text() + "/* */\n")  # the source
    assert build.run(cmd) is True
    assert build.run(cmd) is False
    out.write_bytes(b"changed by hand")                # an output that is not what the command wrote
    assert build.run(cmd) is True
    assert out.read_bytes() != b"changed by hand"


def test_a_failed_compile_leaves_no_key(tmp_path):
    build = _load_build()
    args, out = _tiny_project(tmp_path)
    cmd = ["cc", "-shared", "-fPIC", *args]
    assert build.run(cmd) is True
    (tmp_path / "lib.c").write_text("this is not C\n")
    with pytest.raises(BuildError):
        build.run(cmd)
    assert not buildcache.key_file(out).exists()
    (tmp_path / "lib.c").write_text("int answer(void) { return 1; }\n")
    assert build.run(cmd) is True


def test_key_includes_the_compiler_version(tmp_path):
    """The same compiler path, upgraded: its --version changes, and so does the key."""
    build = _load_build()
    args, _ = _tiny_project(tmp_path)
    version = tmp_path / "version"
    compiler = tmp_path / "mycc"
    compiler.write_text(f'#!/bin/sh\nif [ "$1" = --version ]; then cat "{version}"; exit 0; fi\nexec cc "$@"\n')
    compiler.chmod(0o755)
    cmd = [str(compiler), "-shared", "-fPIC", *args]
    version.write_text("mycc 1.0\n")
    assert build.run(cmd) is True
    buildcache._versions.clear()
    assert build.run(cmd) is False
    version.write_text("mycc 2.0\n")
    buildcache._versions.clear()
    assert build.run(cmd) is True


def test_help_lists_every_target():
    done = subprocess.run([sys.executable, str(ROOT / "build.py"), "--help"], capture_output=True, text=True)
    assert done.returncode == 0
    assert "{fmu,fuzz,bench}" in done.stdout
    bench = subprocess.run([sys.executable, str(ROOT / "build.py"), "bench", "--help"], capture_output=True, text=True)
    assert bench.returncode == 0 and "--no-docs" in bench.stdout and "--render" in bench.stdout
