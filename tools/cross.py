"""The cross toolchains and a static CVODE cross-built for each from the SUNDIALS sources of
Debian's source package: mingw-w64 for Windows (x86_64), gcc-aarch64-linux-gnu for Linux on
aarch64 (ARM64).

    python tools/cross.py                  build (or reuse) build/cross/sundials-win64, print its paths
    python tools/cross.py aarch64-linux    the same for build/cross/sundials-aarch64-linux

Everything lands in build/cross/ (or $CARTPOLE_CROSS_CACHE) and is made once:

- ``build/cross/src/``: ``apt-get source --download-only sundials`` through a private apt
  configuration (a deb-src entry for Debian bookworm, its own lists folder), so the system's
  apt setup is left alone. It gives the same SUNDIALS release as the host's libsundials-dev
  (6.4.1), whose headers and licence the Linux binaries use.
- ``build/cross/sundials-<target>/``: CVODE, the serial N_Vector and the dense matrix and linear
  solver, built with cmake for the target (``CMAKE_SYSTEM_NAME=Windows`` by x86_64-w64-mingw32-gcc,
  ``Linux`` by aarch64-linux-gnu-gcc, position-independent since it goes into a shared object) as
  static libraries (nothing else of SUNDIALS is configured), installed with their headers.

The checks of a cross-built binary are here too: a DLL's export and import tables (objdump), an
aarch64 shared object's ELF header, dynamic symbols and needed libraries (readelf).

scripts/setup-cross.sh installs the toolchains (gcc-mingw-w64-x86-64, gcc-aarch64-linux-gnu,
cmake, dpkg-dev, wine, qemu-user).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tarfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# the cache: build/cross, or $CARTPOLE_CROSS_CACHE (so that a copy of the tree can share it)
CROSS = Path(os.environ.get("CARTPOLE_CROSS_CACHE") or ROOT / "build" / "cross")
SUNDIALS_VERSION = "6.4.1"
SUNDIALS_LIBS = ["sundials_cvode", "sundials_nvecserial", "sundials_sunmatrixdense", "sundials_sunlinsoldense"]
APT_SOURCES = """Types: deb-src
URIs: http://deb.debian.org/debian
Suites: bookworm
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
"""
# cmake's cross toolchain description: the target's system and processor, its compiler and sysroot
TOOLCHAIN = """set(CMAKE_SYSTEM_NAME {system})
set(CMAKE_SYSTEM_PROCESSOR {processor})
set(CMAKE_C_COMPILER {gcc})
set(CMAKE_FIND_ROOT_PATH {sysroot})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
"""
# the DLL may import from these only: Windows itself and the C runtime every Windows has
ALLOWED_DLL_IMPORTS = ("kernel32.dll", "msvcrt.dll", "api-ms-win-crt-")


@dataclass(frozen=True)
class Target:
    """A platform reached by a cross compiler."""
    name: str          # the cache folder's suffix (sundials-<name>)
    prefix: str        # of the GNU tools: <prefix>gcc, <prefix>objdump, ...
    system: str        # CMAKE_SYSTEM_NAME
    processor: str     # CMAKE_SYSTEM_PROCESSOR
    package: str       # the Debian package of the compiler
    pic: bool          # position-independent archives (linked into an ELF shared object)
    cflags: str = ""   # CMAKE_C_FLAGS of the CVODE build


WIN64 = Target("win64", "x86_64-w64-mingw32-", "Windows", "x86_64", "gcc-mingw-w64-x86-64", pic=False)
# SUNDIALS compiles as gnu99, where gcc fuses a*b+c into one fused multiply-add wherever aarch64 has
# one (x86_64's baseline has none): kept apart, CVODE rounds as on x86_64, as the FMU's own code
# (-std=c99) does
AARCH64_LINUX = Target("aarch64-linux", "aarch64-linux-gnu-", "Linux", "aarch64", "gcc-aarch64-linux-gnu", pic=True,
                       cflags="-ffp-contract=off")
PREFIX = WIN64.prefix
# what an aarch64 FMU binary may need at run time: glibc's C and maths libraries (the dynamic
# loader, ld-linux-aarch64.so.1, is named by no shared object)
AARCH64_RUNTIME_LIBS = frozenset({"libc.so.6", "libm.so.6"})
# qemu-aarch64 (Debian: qemu-user) runs aarch64 programs on another machine, with the cross
# toolchain's aarch64 glibc (libc6-arm64-cross) as their root for the loader and libraries
QEMU_AARCH64 = "qemu-aarch64"
AARCH64_SYSROOT = Path("/usr/aarch64-linux-gnu")


class CrossError(RuntimeError):
    pass


def say(message: str) -> None:
    print(f"[cross] {message}", flush=True)


def compiler(target: Target = WIN64) -> str | None:
    """The target's gcc when installed (x86_64-w64-mingw32-gcc, Debian: gcc-mingw-w64-x86-64;
    aarch64-linux-gnu-gcc, Debian: gcc-aarch64-linux-gnu), else None."""
    return shutil.which(target.prefix + "gcc")


def _run(cmd: list[str], cwd: Path, log: Path) -> None:
    with open(log, "a") as out:
        out.write(f"$ {' '.join(cmd)}\n")
        out.flush()
        result = subprocess.run(cmd, cwd=cwd, stdout=out, stderr=subprocess.STDOUT)
    if result.returncode != 0:
        tail = "\n".join(log.read_text().splitlines()[-25:])
        raise CrossError(f"command failed ({result.returncode}): {' '.join(cmd)}\n{tail}")


def sundials_source(cache: Path = CROSS) -> Path:
    """The unpacked SUNDIALS source tree, fetched with apt-get source the first time."""
    src = cache / "src"
    tree = src / f"sundials-{SUNDIALS_VERSION}"
    if (tree / "CMakeLists.txt").exists():
        return tree
    if shutil.which("apt-get") is None:
        raise CrossError("apt-get not found: the SUNDIALS sources come from Debian's source package")
    src.mkdir(parents=True, exist_ok=True)
    apt = cache / "apt"
    (apt / "lists" / "partial").mkdir(parents=True, exist_ok=True)
    (apt / "sundials.sources").write_text(APT_SOURCES)  # deb822: the name must end in .sources
    options = ["-o", f"Dir::Etc::SourceList={apt / 'sundials.sources'}", "-o", "Dir::Etc::SourceParts=/dev/null",
               "-o", f"Dir::State::Lists={apt / 'lists'}", "-o", f"Dir::Cache={apt / 'cache'}"]
    (apt / "cache" / "archives" / "partial").mkdir(parents=True, exist_ok=True)
    log = cache / "apt.log"
    say("fetching the SUNDIALS sources (apt-get source sundials, Debian bookworm)")
    _run(["apt-get", "-q", *options, "update"], src, log)
    _run(["apt-get", "-q", *options, "source", "--download-only", "sundials"], src, log)
    archives = sorted(src.glob(f"sundials_{SUNDIALS_VERSION}*.orig.tar.*"))
    if not archives:
        raise CrossError(f"apt-get source gave no sundials_{SUNDIALS_VERSION} orig archive in {src}")
    with tarfile.open(archives[0]) as tar:
        tar.extractall(src, filter="data")
    unpacked = next((p for p in src.iterdir() if p.is_dir() and (p / "CMakeLists.txt").exists()), None)
    if unpacked is None:
        raise CrossError(f"{archives[0].name} has no CMake source tree")
    if unpacked != tree:
        unpacked.rename(tree)
    return tree


def sundials_win64(cache: Path = CROSS) -> tuple[Path, list[Path]]:
    """Include directory and static archives of CVODE for win64, cross-built the first time."""
    return sundials_static(WIN64, cache)


def sundials_aarch64_linux(cache: Path = CROSS) -> tuple[Path, list[Path]]:
    """Include directory and static archives of CVODE for aarch64-linux, cross-built the first time."""
    return sundials_static(AARCH64_LINUX, cache)


def sundials_static(target: Target, cache: Path = CROSS) -> tuple[Path, list[Path]]:
    """Include directory and static archives of CVODE for the target, cross-built the first time."""
    install = cache / f"sundials-{target.name}"
    archives = [install / "lib" / f"lib{lib}.a" for lib in SUNDIALS_LIBS]
    if all(a.exists() for a in archives) and (install / "include" / "cvode" / "cvode.h").exists():
        return install / "include", archives
    gcc = compiler(target)
    if gcc is None:
        raise CrossError(f"{target.prefix}gcc not found: run scripts/setup-cross.sh "
                         f"(apt-get install {target.package})")
    # the system's cmake, or the one pip installs into the virtual environment (requirements.txt)
    cmake = shutil.which("cmake") or shutil.which("cmake", path=str(Path(sys.executable).parent))
    if cmake is None:
        raise CrossError("cmake not found: run scripts/setup-cross.sh (apt-get install cmake)")
    tree = sundials_source(cache)
    work = cache / f"sundials-{target.name}-build"
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    log = cache / f"sundials-{target.name}.log"
    log.write_text("")
    started = time.monotonic()
    say(f"cross-building CVODE {SUNDIALS_VERSION} for {target.name} (static, {target.prefix}gcc)")
    off = ["ARKODE", "CVODES", "IDA", "IDAS", "KINSOL", "CPODES"]
    toolchain = work / f"{target.name}.cmake"
    toolchain.write_text(TOOLCHAIN.format(system=target.system, processor=target.processor, gcc=gcc,
                                          sysroot=Path(gcc).resolve().parent.parent / target.prefix[:-1]))
    _run([cmake, "-S", str(tree), "-B", str(work), "-G", "Unix Makefiles", f"-DCMAKE_TOOLCHAIN_FILE={toolchain}",
          "-DCMAKE_BUILD_TYPE=Release", f"-DCMAKE_INSTALL_PREFIX={install}",
          "-DBUILD_SHARED_LIBS=OFF", "-DBUILD_STATIC_LIBS=ON", "-DBUILD_CVODE=ON",
          *[f"-DBUILD_{m}=OFF" for m in off],
          "-DEXAMPLES_ENABLE_C=OFF", "-DEXAMPLES_ENABLE_CXX=OFF", "-DEXAMPLES_INSTALL=OFF",
          "-DBUILD_FORTRAN_MODULE_INTERFACE=OFF", "-DBUILD_BENCHMARKS=OFF", "-DENABLE_MPI=OFF",
          "-DENABLE_OPENMP=OFF", "-DENABLE_PTHREAD=OFF", "-DSUNDIALS_INDEX_SIZE=64",
          "-DSUNDIALS_PRECISION=double", *(["-DCMAKE_POSITION_INDEPENDENT_CODE=ON"] if target.pic else []),
          *([f"-DCMAKE_C_FLAGS={target.cflags}"] if target.cflags else [])],
         work, log)
    jobs = str(os.cpu_count() or 2)
    for lib in SUNDIALS_LIBS:
        _run([cmake, "--build", str(work), "-j", jobs, "--target", f"{lib}_static"], work, log)
    _install_selected(tree, work, install)
    missing = [a.name for a in archives if not a.exists()]
    if missing:
        raise CrossError(f"the SUNDIALS cross build did not produce {missing} (see {log})")
    (cache / f"sundials-{target.name}.seconds").write_text(f"{time.monotonic() - started:.1f}\n")
    say(f"CVODE for {target.name} ready in {time.monotonic() - started:.0f} s: {install}")
    return install / "include", archives


def _install_selected(tree: Path, work: Path, install: Path) -> None:
    """Only the four archives were built: install them with SUNDIALS' headers (those of the
    source's include/ and the generated sundials_config.h, sundials_export.h)."""
    include = install / "include"
    lib = install / "lib"
    shutil.rmtree(install, ignore_errors=True)
    lib.mkdir(parents=True)
    shutil.copytree(tree / "include", include)
    for generated in (work / "include").rglob("*.h"):
        target = include / generated.relative_to(work / "include")
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(generated, target)
    for name in SUNDIALS_LIBS:
        built = sorted(work.rglob(f"lib{name}*.a"))
        if built:
            shutil.copy2(built[0], lib / f"lib{name}.a")


def dll_imports(dll: Path) -> list[str]:
    """The DLLs that dll imports from (objdump -p)."""
    text = subprocess.run([PREFIX + "objdump", "-p", str(dll)], capture_output=True, text=True,
                          check=True).stdout
    return sorted({line.split(":", 1)[1].strip() for line in text.splitlines() if "DLL Name:" in line})


def dll_exports(dll: Path) -> list[str]:
    """The names that dll exports (objdump -p, the export table)."""
    text = subprocess.run([PREFIX + "objdump", "-p", str(dll)], capture_output=True, text=True,
                          check=True).stdout
    names, in_table = [], False
    for line in text.splitlines():
        if line.startswith("[Ordinal/Name Pointer] Table"):
            in_table = True
            continue
        if in_table:
            if not line.strip():
                break
            names.append(line.split()[-1])
    return sorted(names)


def check_dll(dll: Path, api: str) -> None:
    """Only `api`... functions exported, nothing imported but Windows and its C runtime."""
    foreign = [s for s in dll_exports(dll) if not s.startswith(api)]
    if foreign:
        raise CrossError(f"{dll.name} exports symbols other than the FMI API: {foreign[:10]}")
    imports = dll_imports(dll)
    bad = [d for d in imports if not d.lower().startswith(ALLOWED_DLL_IMPORTS)]
    if bad:
        raise CrossError(f"{dll.name} needs {bad} at run time (only {', '.join(ALLOWED_DLL_IMPORTS)} allowed)")
    say(f"  {dll.name}: exports {len(dll_exports(dll))} {api} functions, imports {', '.join(imports)}")


def _readelf(binary: Path, *options: str) -> str:
    """readelf's report (binutils' readelf reads the ELF files of every machine)."""
    return subprocess.run(["readelf", *options, str(binary)], capture_output=True, text=True, check=True).stdout


def elf_machine(binary: Path) -> str:
    """The ELF header's class, type and machine, e.g. "ELF64 DYN AArch64"."""
    header = dict(line.strip().split(":", 1) for line in _readelf(binary, "-h").splitlines()[1:] if ":" in line)
    return " ".join([header["Class"].strip(), header["Type"].split()[0], header["Machine"].strip()])


def elf_exports(binary: Path) -> list[str]:
    """The functions and objects that binary exports: its defined global dynamic symbols."""
    names = set()
    for line in _readelf(binary, "--dyn-syms", "-W").splitlines():
        fields = line.split()
        # Num: Value Size Type Bind Vis Ndx Name
        if len(fields) >= 8 and fields[0].endswith(":") and fields[4] in ("GLOBAL", "WEAK") and fields[6] != "UND":
            names.add(fields[7].split("@")[0])
    return sorted(names)


def elf_needed(binary: Path) -> list[str]:
    """The shared libraries that binary needs at run time (its DT_NEEDED entries)."""
    return sorted(line.split("[", 1)[1].split("]", 1)[0] for line in _readelf(binary, "-d").splitlines()
                  if "(NEEDED)" in line)


def check_aarch64_so(binary: Path, api: str) -> None:
    """An aarch64 ELF shared object, only `api`... functions exported, nothing needed but glibc's
    libc and libm."""
    machine = elf_machine(binary)
    if machine != "ELF64 DYN AArch64":
        raise CrossError(f"{binary.name} is {machine}, not an aarch64 shared object")
    exported = elf_exports(binary)
    foreign = [s for s in exported if not s.startswith(api)]
    if foreign:
        raise CrossError(f"{binary.name} exports symbols other than the FMI API: {foreign[:10]}")
    if not exported:
        raise CrossError(f"{binary.name} exports no {api} function")
    needed = elf_needed(binary)
    bad = [lib for lib in needed if lib not in AARCH64_RUNTIME_LIBS]
    if bad:
        raise CrossError(f"{binary.name} needs {bad} at run time (only {', '.join(sorted(AARCH64_RUNTIME_LIBS))})")
    say(f"  {binary.name}: {machine}, exports {len(exported)} {api} functions, needs {', '.join(needed)}")


TARGETS = {t.name: t for t in (WIN64, AARCH64_LINUX)}

if __name__ == "__main__":
    try:
        chosen = sys.argv[1] if len(sys.argv) > 1 else WIN64.name
        if chosen not in TARGETS:
            raise CrossError(f"unknown target {chosen} (one of {', '.join(TARGETS)})")
        include, libs = sundials_static(TARGETS[chosen])
    except CrossError as e:
        print(f"[cross] error: {e}", file=sys.stderr)
        sys.exit(1)
    print(include)
    for a in libs:
        print(a)
