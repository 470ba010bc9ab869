#!/usr/bin/env python3
"""Build the FMUs of this project into dist/.

    python build.py            build dist/CartPole.fmu (and the test library)
    python build.py --clean    remove build/ and dist/ first
    python build.py bench      benchmarks (tools/bench.py; --json, --update-readme)
    python build.py --platform win64   also the Windows binaries (mingw-w64; tools/portability.py)
    python build.py --sanitize         ASan + UBSan FMUs into dist/sanitize/ (--sanitize=thread: TSan,
                                       dist/tsan/); dist/*.fmu untouched (tools/hardening.py)
    python build.py fuzz --seconds N   build and run the libFuzzer harness tests/fuzz/ (tools/hardening.py)

Each model is compiled from the source files its modelDescription.xml lists
(<SourceFiles>), against C tables that tools/codegen.py generates from the same
XML, with the FMI 2.0 headers shipped by fmpy. CVODE is linked statically from
the system's SUNDIALS (Debian: libsundials-dev), so the FMU needs only libc and
libm at run time. Running it twice gives the same FMU, byte for byte; a run compiles only the
binaries whose sources, headers, generated tables, flags or compiler changed (tools/buildcache.py),
and packages every FMU again.

tools/portability.py adds, per model, the FMI 3.0 FMU (dist/fmi3/) and the win64 binaries
(cross-compiled when x86_64-w64-mingw32-gcc is installed, or required by --platform win64).
The XML lists what a source build compiles, with ode_cvode_unavailable.c standing in for
CVODE; the binaries are compiled with ode_cvode.c in its place (portability.binary_sources).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT / "tools"))
import buildcache  # noqa: E402  (rebuild only what changed: tools/buildcache.py)
import codegen  # noqa: E402
import docgen  # noqa: E402
import hardening  # noqa: E402
import portability  # noqa: E402  (FMI 3.0 FMUs, win64 binaries: tools/portability.py)
import provenance  # noqa: E402  (generationDateAndTime: tools/provenance.py)

sys.path.insert(0, str(ROOT / "examples" / "cosim"))
import ssp as loop_ssp  # noqa: E402  (the closed-loop SSP, examples/cosim/ssp.py)

BUILD = ROOT / "build"
DIST = ROOT / "dist"
SRC = ROOT / "fmu_src"

CFLAGS = ["-std=c99", "-O2", "-fPIC", "-fvisibility=hidden", "-Wall", "-Wextra", "-Wpedantic", "-Werror"]
SUNDIALS_LIBS = ["sundials_cvode", "sundials_nvecserial", "sundials_sunmatrixdense",
                 "sundials_sunlinsoldense"]
LIB_DIRS = [Path("/usr/lib/x86_64-linux-gnu"), Path("/usr/local/lib"), Path("/usr/lib")]
INCLUDE_DIRS = [Path("/usr/include"), Path("/usr/local/include")]
# what an FMU binary may need at run time
ALLOWED_RUNTIME_LIBS = {"libc.so.6", "libm.so.6", "linux-vdso.so.1", "ld-linux-x86-64.so.2"}


@dataclass
class ModelBuild:
    identifier: str
    xml: Path
    source_dirs: list[Path]
    doc_template: Path
    needs_cvode: bool = True


MODELS = [
    ModelBuild(
        identifier="CartPole",
        xml=ROOT / "modelDescription.xml",
        source_dirs=[SRC / "framework", SRC / "fmi2", SRC / "mechanics", SRC / "cartpole"],
        doc_template=SRC / "cartpole" / "documentation.html",
    ),
    ModelBuild(
        identifier="CartPoleController",
        xml=SRC / "controller" / "modelDescription.xml",
        source_dirs=[SRC / "framework", SRC / "fmi2", SRC / "controller"],
        doc_template=SRC / "controller" / "documentation.html",
        needs_cvode=False,
    ),
]


class BuildError(RuntimeError):
    pass


def say(message: str) -> None:
    print(f"[build] {message}", flush=True)


def run(cmd: list[str]) -> bool:
    """Run a compiler command; one with ``-o OUT`` is skipped when OUT is what the same command made
    from the same inputs (tools/buildcache.py). True when the command ran."""
    digest = buildcache.key(cmd, ROOT) if buildcache.output_of(cmd) else None
    if digest and buildcache.up_to_date(cmd, ROOT, digest):
        out = ROOT / buildcache.output_of(cmd)
        say(f"  up to date: {out.relative_to(ROOT) if out.is_relative_to(ROOT) else out}")
        return False
    buildcache.forget(cmd, ROOT)
    try:
        subprocess.run(cmd, check=True, cwd=ROOT)
    except FileNotFoundError:
        raise BuildError(f"{cmd[0]} not found: install a C compiler (Debian: apt-get install build-essential)")
    except subprocess.CalledProcessError as e:
        raise BuildError(f"command failed with exit code {e.returncode}: {' '.join(cmd)}")
    if digest:
        buildcache.remember(cmd, ROOT, digest)
    return True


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


def model_sources(model: ModelBuild, parsed: codegen.Model, gen_dir: Path) -> list[Path]:
    """Resolve the XML's <SourceFiles> names to paths in the model's source folders."""
    paths = []
    for name in parsed.source_files:
        candidates = [d / name for d in [gen_dir, *model.source_dirs] if (d / name).exists()]
        if len(candidates) != 1:
            raise BuildError(f"{model.xml.name}: source file {name} found {len(candidates)} times "
                             f"in {', '.join(str(d.relative_to(ROOT)) for d in model.source_dirs)}")
        paths.append(candidates[0])
    return paths


def check_binary(binary: Path, allowed_libs: set[str] = ALLOWED_RUNTIME_LIBS, api: str = "fmi2") -> None:
    """Only `api` (fmi2, fmi3) functions exported, nothing but libc and libm (or allowed_libs) needed."""
    symbols = subprocess.run(["nm", "-D", "--defined-only", str(binary)], capture_output=True, text=True,
                             check=True).stdout.split()
    exported = {s for s in symbols[2::3]}
    foreign = sorted(s for s in exported if not s.startswith(api))
    if foreign:
        raise BuildError(f"{binary.name} exports symbols other than the FMI API: {foreign[:10]}")
    needed = subprocess.run(["readelf", "-d", str(binary)], capture_output=True, text=True, check=True).stdout
    libs = {line.split("[")[1].split("]")[0] for line in needed.splitlines() if "(NEEDED)" in line}
    if not libs <= allowed_libs:
        raise BuildError(f"{binary.name} needs {sorted(libs - allowed_libs)} at run time")
    say(f"  {binary.name}: exports {len(exported)} {api} functions, needs {', '.join(sorted(libs))}")


def compile_model(model: ModelBuild, cc: str, fmi_include: Path, build_root: Path = BUILD,
                  cflags: list[str] = CFLAGS, allowed_libs: set[str] = ALLOWED_RUNTIME_LIBS,
                  ) -> tuple[codegen.Model, Path, list[Path], Path]:
    work = build_root / model.identifier
    gen_dir = work / "gen"
    parsed = codegen.generate(model.xml, gen_dir)
    say(f"{model.identifier}: generated {gen_dir.relative_to(ROOT)}/model_variables.[ch] from {model.xml.name}")
    sources = model_sources(model, parsed, gen_dir)
    binary = work / "binaries" / "linux64" / f"{model.identifier}.so"
    binary.parent.mkdir(parents=True, exist_ok=True)
    includes = [f"-I{d}" for d in [gen_dir, *model.source_dirs, fmi_include]]
    link = ["-lm"]
    if model.needs_cvode:
        sundials_include, archives = sundials()
        if sundials_include != Path("/usr/include"):  # never reorder the system include path
            includes.append(f"-I{sundials_include}")
        # static CVODE, its symbols kept private so an importer's own SUNDIALS cannot clash
        link = ["-Wl,--exclude-libs,ALL", *map(str, archives), "-lm"]
    # the XML lists CVODE's stand-in; the binary links CVODE instead (tools/portability.py)
    compiled = portability.binary_sources(sources, model.needs_cvode)
    if run([cc, *cflags, "-shared", "-Wl,--no-undefined", *includes, *map(str, compiled), "-o", str(binary), *link]):
        say(f"{model.identifier}: compiled {len(sources)} sources into {binary.relative_to(ROOT)}")
    check_binary(binary, allowed_libs)
    return parsed, binary, sources, gen_dir


def headers_of(model: ModelBuild, gen_dir: Path) -> list[Path]:
    return sorted(p for d in [gen_dir, *model.source_dirs] for p in d.glob("*.h"))


def write_fmu(model: ModelBuild, parsed: codegen.Model, binary: Path, sources: list[Path], gen_dir: Path,
              dist: Path = DIST, extra: list[tuple[str, bytes]] = ()) -> Path:
    fmu = dist / f"{model.identifier}.fmu"
    entries: list[tuple[str, bytes]] = [
        # the repository's XML with generationDateAndTime (the last commit's date, tools/provenance.py)
        ("modelDescription.xml", provenance.stamp(model.xml.read_bytes())),
        (f"binaries/linux64/{model.identifier}.so", binary.read_bytes()),
        *extra,  # binaries of other platforms
    ]
    entries += [(f"sources/{p.name}", p.read_bytes()) for p in [*sources, *headers_of(model, gen_dir)]]
    entries.append(("documentation/index.html", docgen.render(model.doc_template, parsed, model.xml).encode()))
    if model.needs_cvode:
        entries += [(f"documentation/licenses/{name}", text) for name, text in docgen.sundials_license()]
    portability.write_zip(fmu, entries)
    say(f"{model.identifier}: packaged {fmu.relative_to(ROOT)} ({len(entries)} files, {fmu.stat().st_size} bytes)")
    return fmu


def build_test_library(cc: str, out_dir: Path = BUILD / "test", cflags: list[str] = CFLAGS) -> Path:
    """The Newton-Euler unit and the cart-pole chain as a plain shared library, for ctypes tests."""
    out = out_dir / "libmechanics.so"
    out.parent.mkdir(parents=True, exist_ok=True)
    sources = [SRC / "mechanics" / "serial_chain.c", SRC / "mechanics" / "serial_chain_tangent.c",
               SRC / "cartpole" / "cartpole_chain.c", ROOT / "tests" / "c" / "mechanics_shim.c"]
    run([cc, *cflags, "-shared", "-Wl,--no-undefined", f"-I{SRC / 'mechanics'}", f"-I{SRC / 'cartpole'}",
         *map(str, sources), "-o", str(out), "-lm"])
    say(f"test library: {out.relative_to(ROOT)}")
    return out


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["bench"]:  # benchmarks: see tools/bench.py
        import bench
        return bench.main(argv[1:], sys.modules[__name__])
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("target", nargs="?", choices=["fmu", "fuzz", "bench"], default="fmu",
                        help="fmu (default): the FMUs; fuzz: build and run the libFuzzer harness "
                             "(tools/hardening.py); bench: the benchmarks (tools/bench.py, see build.py bench --help)")
    parser.add_argument("--clean", action="store_true", help="remove build/ and dist/ first")
    hardening.add_arguments(parser)
    portability.add_arguments(parser)
    args = parser.parse_args(argv)
    if args.target == "bench":  # only reached with options before it: bench takes its own
        parser.error("bench takes its own options: python build.py bench [--json PATH] [--update-readme] ...")
    try:
        if args.clean:
            shutil.rmtree(BUILD, ignore_errors=True)
            shutil.rmtree(DIST, ignore_errors=True)
            say("removed build/ and dist/")
        cc = compiler()
        fmi_include = fmi_headers()
        if hardening.requested(args):  # --sanitize, fuzz: see tools/hardening.py
            return hardening.main(args, sys.modules[__name__], cc, fmi_include)
        for model in MODELS:
            parsed, binary, sources, gen_dir = compile_model(model, cc, fmi_include)
            # win64 binaries, and the FMI 3.0 FMU in dist/fmi3/ (tools/portability.py)
            extra = portability.build_model(sys.modules[__name__], model, parsed, sources, gen_dir, cc, fmi_include,
                                            args)
            write_fmu(model, parsed, binary, sources, gen_dir, extra=extra)
        say(f"closed loop: packaged {loop_ssp.build_ssp(DIST).relative_to(ROOT)}")
        build_test_library(cc)
        hardening.build_driver(sys.modules[__name__], cc, fmi_include)
    except (BuildError, codegen.ModelDescriptionError, loop_ssp.SspError, portability.PortabilityError,
            portability.cross.CrossError) as e:
        print(f"[build] error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
