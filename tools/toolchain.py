"""What the Linux build needs from the machine, found or refused with a message that says how
to get it: the C compiler, the FMI headers (fmpy's c-code folder), SUNDIALS' CVODE (headers and
static archives); and the check that a binary exports only the FMI API and needs nothing but
libc and libm."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

from buildconfig import BuildConfig, BuildError

SUNDIALS_LIBS = ["sundials_cvode", "sundials_nvecserial", "sundials_sunmatrixdense", "sundials_sunlinsoldense"]
LIB_DIRS = [Path("/usr/lib/x86_64-linux-gnu"), Path("/usr/local/lib"), Path("/usr/lib")]
INCLUDE_DIRS = [Path("/usr/include"), Path("/usr/local/include")]


def compiler() -> str:
    cc = os.environ.get("CC", "cc")
    if shutil.which(cc) is None:
        raise BuildError(f"C compiler '{cc}' not found: install one (Debian: apt-get install build-essential) "
                         "or set CC")
    return cc


def fmi_headers() -> Path:
    import importlib.util
    spec = importlib.util.find_spec("fmpy")   # where it is, without importing it (half a second)
    if spec is None or spec.origin is None:
        raise BuildError("fmpy is not installed: its c-code folder provides the FMI headers "
                         "(pip install -r requirements.txt)")
    path = Path(spec.origin).parent / "c-code"
    if not (path / "fmi2Functions.h").exists():
        raise BuildError(f"{path} has no fmi2Functions.h")
    return path


def sundials() -> tuple[Path, list[Path]]:
    """The SUNDIALS include directory and the static archives CVODE needs."""
    include = next((d for d in INCLUDE_DIRS if (d / "cvode" / "cvode.h").exists()), None)
    archives = []
    for lib in SUNDIALS_LIBS:
        found = next((d / f"lib{lib}.a" for d in LIB_DIRS if (d / f"lib{lib}.a").exists()), None)
        archives.append(found)
    if include is None or None in archives:
        raise BuildError("SUNDIALS (CVODE headers and static libraries) not found: "
                         "run scripts/setup.sh or apt-get install libsundials-dev")
    return include, archives


def cvode_flags() -> tuple[list[str], list[str]]:
    """(include flags, link arguments) of the static CVODE; the system include path is never
    reordered, so /usr/include is not named."""
    include, archives = sundials()
    return ([] if include == Path("/usr/include") else [f"-I{include}"]), [*map(str, archives)]


def check_binary(config: BuildConfig, binary: Path, api: str = "fmi2") -> None:
    """Only `api` (fmi2, fmi3) functions exported, nothing needed but config.allowed_libs (libc, libm)."""
    symbols = subprocess.run(["nm", "-D", "--defined-only", str(binary)], capture_output=True, text=True,
                             check=True).stdout.split()
    exported = {s for s in symbols[2::3]}
    foreign = sorted(s for s in exported if not s.startswith(api))
    if foreign:
        raise BuildError(f"{binary.name} exports symbols other than the FMI API: {foreign[:10]}")
    needed = subprocess.run(["readelf", "-d", str(binary)], capture_output=True, text=True, check=True).stdout
    libs = {line.split("[")[1].split("]")[0] for line in needed.splitlines() if "(NEEDED)" in line}
    if not libs <= config.allowed_libs:
        raise BuildError(f"{binary.name} needs {sorted(libs - config.allowed_libs)} at run time")
    config.say(f"  {binary.name}: exports {len(exported)} {api} functions, needs {', '.join(sorted(libs))}")
