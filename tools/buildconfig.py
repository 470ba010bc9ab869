"""What every build step receives: the models, the folders, the compiler and its flags, and how
to run a command and say what happened.

build.py makes one BuildConfig and hands it to the tools (fmu_build, fmi3_packaging, hardening,
bench); a variant of the build (the sanitized FMUs, a test's own build folder) is the same
configuration with some fields replaced (``config.variant(...)``), never a module that fakes
build.py.
"""

from __future__ import annotations

import dataclasses
import subprocess
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import buildcache

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "fmu_src"
CFLAGS = ("-std=c99", "-O2", "-fPIC", "-fvisibility=hidden", "-Wall", "-Wextra", "-Wpedantic", "-Werror")
# what an FMU binary may need at run time
ALLOWED_RUNTIME_LIBS = frozenset({"libc.so.6", "libm.so.6", "linux-vdso.so.1", "ld-linux-x86-64.so.2"})
# the variable table tools/codegen.py generates from the XML, compiled with the sources
GENERATED_SOURCE = "model_variables.c"
# SUNDIALS cannot travel as source: a source build compiles CVODE's stand-in, the shipped binaries
# the integrator in its place (fmi3_packaging.binary_sources)
CVODE_INTEGRATOR = "ode_cvode.c"
CVODE_STAND_IN = "ode_cvode_unavailable.c"


class BuildError(RuntimeError):
    """A build step that cannot go on; the message says what is missing or failed."""


@dataclass
class ModelBuild:
    """One model: its identifier, its XML (the source of truth), where its C sources are."""
    identifier: str
    xml: Path
    source_dirs: list[Path]
    doc_template: Path
    needs_cvode: bool = True
    # its Newton-Euler chain, run outside the FMU by the ctypes tests and the benchmark: (the chain's
    # source in the model's folder, its shim in tests/c/); None for models without one
    chain: tuple[str, str] | None = None

    @property
    def folder(self) -> Path:
        """The model's own source folder (the last of its source folders)."""
        return self.source_dirs[-1]

    def sources(self, gen_dir: Path) -> list[Path]:
        """What a source build of the model compiles, which its packaged XML lists (FMI 2.0
        <SourceFiles>, FMI 3.0 sources/buildDescription.xml): every C file of its source folders,
        folder by folder, names sorted, but the CVODE integrator (its stand-in is among them), then
        the variable table generated into gen_dir. A new file in a source folder needs no list.
        sources/ is one folder, so a name may be in one source folder only."""
        paths = [p for d in self.source_dirs for p in sorted(d.glob("*.c")) if p.name != CVODE_INTEGRATOR]
        paths.append(gen_dir / GENERATED_SOURCE)
        names = [p.name for p in paths]
        twice = sorted({name for name in names if names.count(name) > 1})
        if twice:
            raise BuildError(f"{self.identifier}: {', '.join(twice)} in more than one of its source folders "
                             f"({', '.join(str(d) for d in self.source_dirs)}): the FMU's sources/ is one folder")
        return paths


def say(message: str) -> None:
    print(f"[build] {message}", flush=True)


@dataclass(frozen=True)
class BuildConfig:
    models: tuple[ModelBuild, ...]
    cc: str                                   # the C compiler (toolchain.compiler())
    fmi_include: Path                         # the FMI headers (toolchain.fmi_headers())
    loops: tuple = ()                         # ssp.Loop: the closed loops packaged as SSP files
    root: Path = ROOT
    build_dir: Path = ROOT / "build"
    dist: Path = ROOT / "dist"
    src: Path = SRC
    cflags: tuple[str, ...] = CFLAGS
    allowed_libs: frozenset[str] = ALLOWED_RUNTIME_LIBS
    say: Callable[[str], None] = field(default=say, compare=False)

    def variant(self, **changes) -> "BuildConfig":
        """The same build with some fields replaced (other folders, flags, allowed libraries)."""
        return dataclasses.replace(self, **changes)

    def model(self, identifier: str) -> ModelBuild:
        found = [m for m in self.models if m.identifier == identifier]
        if len(found) != 1:
            raise BuildError(f"no model {identifier} in the build (models: "
                             f"{', '.join(m.identifier for m in self.models)})")
        return found[0]

    def shown(self, path: Path) -> Path:
        """path relative to the tree when it is inside it, for messages."""
        return path.relative_to(self.root) if path.is_relative_to(self.root) else path

    def run(self, cmd: list[str]) -> bool:
        """Run a compiler command; one with ``-o OUT`` is skipped when OUT is what the same command
        made from the same inputs (tools/buildcache.py). True when the command ran."""
        digest = buildcache.key(cmd, self.root) if buildcache.output_of(cmd) else None
        if digest and buildcache.up_to_date(cmd, self.root, digest):
            self.say(f"  up to date: {self.shown(self.root / buildcache.output_of(cmd))}")
            return False
        buildcache.forget(cmd, self.root)
        try:
            subprocess.run(cmd, check=True, cwd=self.root)
        except FileNotFoundError:
            raise BuildError(f"{cmd[0]} not found: install a C compiler (Debian: apt-get install build-essential)")
        except subprocess.CalledProcessError as e:
            raise BuildError(f"command failed with exit code {e.returncode}: {' '.join(cmd)}")
        if digest:
            buildcache.remember(cmd, self.root, digest)
        return True
