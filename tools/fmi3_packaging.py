"""Any FMI tool, any platform: the FMI 3.0 FMUs and the Windows and aarch64 binaries beside
build.py's FMI 2.0 Linux build, one hook per model.

    python build.py                            linux64, and each cross platform whose compiler is installed
                                               (win64: x86_64-w64-mingw32-gcc, aarch64-linux: aarch64-linux-gnu-gcc)
    python build.py --platform win64           linux64 and win64 (an error when the cross toolchain is missing)
    python build.py --platform aarch64-linux   linux64 and aarch64-linux (likewise)
    python build.py --platform all             linux64, win64 and aarch64-linux (likewise)
    python build.py --platform linux64         linux64 only

For every model of the build (``BuildConfig.models``, tools/buildconfig.py) this adds

- to ``dist/<id>.fmu`` (FMI 2.0): ``binaries/win64/<id>.dll`` (with win64); FMI 2.0 names no
  platform for Linux on aarch64, so its FMUs carry none;
- ``dist/fmi3/<id>.fmu`` (FMI 3.0): ``modelDescription.xml`` generated from the FMI 2.0 one
  (tools/fmi3_description.py), ``binaries/x86_64-linux/<id>.so``, ``binaries/x86_64-windows/<id>.dll``
  (with win64), ``binaries/aarch64-linux/<id>.so`` (with aarch64-linux), ``sources/`` with
  ``buildDescription.xml``, ``documentation/``. The same sources as FMI 2.0, with
  fmu_src/fmi3/fmi3_api.c in place of fmu_src/fmi2/fmi2_api.c.

The cross compilers and CVODE cross-built for each are in tools/cross.py; docs/platforms.md says
which FMU carries which platform and how each is tested.

The integrators, one rule: the packaged model descriptions list what a source build compiles
(``ModelBuild.sources``, tools/buildconfig.py). That is ``ode_explicit.c`` (Dormand-Prince 5(4),
the default Co-Simulation integrator, no dependency) and ``ode_cvode_unavailable.c``, which
stands in for CVODE, since SUNDIALS cannot travel as source: a source build refuses
``integrator = 2 (cvode)`` with a message. The binaries this project ships are compiled with
``ode_cvode.c`` (SUNDIALS CVODE, linked statically) in place of the stand-in: ``binary_sources``
makes that one substitution, for every platform. So ``sources/`` builds as it is, and with the
default integrator a source build computes what the binaries compute, bit for bit
(tests/test_source_build.py).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import cross
import docgen
import fmi3_description
import toolchain
from cartpole_fmu.archive import write_zip
from buildconfig import CVODE_INTEGRATOR, CVODE_STAND_IN, BuildConfig, ModelBuild
# mingw-w64's C99 stdio (%zu and friends on msvcrt), linked statically from libmingwex
WIN_CFLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-D__USE_MINGW_ANSI_STDIO=1"]


@dataclass(frozen=True)
class Platform:
    name: str          # as given to --platform, and FMI 2.0's binaries folder (when in_fmi2)
    fmi3_folder: str   # FMI 3.0's binaries folder
    suffix: str
    in_fmi2: bool = True   # FMI 2.0 has a name for it (linux64, win64) and its FMUs carry it
    target: cross.Target | None = None   # the cross compiler that builds it (None: config.cc)


LINUX64 = Platform("linux64", "x86_64-linux", ".so")
WIN64 = Platform("win64", "x86_64-windows", ".dll", target=cross.WIN64)
AARCH64_LINUX = Platform("aarch64-linux", "aarch64-linux", ".so", in_fmi2=False, target=cross.AARCH64_LINUX)
CROSS_PLATFORMS = (WIN64, AARCH64_LINUX)


class PortabilityError(RuntimeError):
    pass


def add_arguments(parser) -> None:
    parser.add_argument("--platform", choices=["auto", "linux64", "win64", "aarch64-linux", "all"], default="auto",
                        help="linux64: Linux (x86_64) binaries only; win64: and Windows (cross-compiled with "
                             "mingw-w64); aarch64-linux: and Linux on aarch64 (FMI 3.0 only, cross-compiled with "
                             "gcc-aarch64-linux-gnu); all: all three; scripts/setup-cross.sh installs the cross "
                             "compilers; auto (default): linux64 and each cross platform whose compiler is installed")


def platforms(args) -> list[Platform]:
    if args.platform == "linux64":
        return [LINUX64]
    if args.platform == "auto":
        return [LINUX64, *(p for p in CROSS_PLATFORMS if cross.compiler(p.target) is not None)]
    wanted = [p for p in CROSS_PLATFORMS if args.platform in ("all", p.name)]
    for p in wanted:
        if cross.compiler(p.target) is None:
            raise PortabilityError(f"--platform {args.platform}: {p.target.prefix}gcc not found; run "
                                   f"scripts/setup-cross.sh (Debian: apt-get install {p.target.package})")
    return [LINUX64, *wanted]


def binary_sources(sources: list[Path], needs_cvode: bool) -> list[Path]:
    """The sources a shipped binary is compiled from: the listed ones, with CVODE in place of
    its stand-in when the model needs it."""
    if not needs_cvode:
        return list(sources)
    return [p.with_name(CVODE_INTEGRATOR) if p.name == CVODE_STAND_IN else p for p in sources]


def fmi3_model(config: BuildConfig, model: ModelBuild) -> ModelBuild:
    """The model's build with fmu_src/fmi3 in place of fmu_src/fmi2."""
    dirs = [config.src / "fmi3" if d == config.src / "fmi2" else d for d in model.source_dirs]
    return dataclasses.replace(model, source_dirs=dirs)


def headers_of(model: ModelBuild, gen_dir: Path) -> list[Path]:
    """The headers a source FMU ships: the generated tables' and those of the source folders."""
    return sorted(p for d in [gen_dir, *model.source_dirs] for p in d.glob("*.h"))


def compile_binary(config: BuildConfig, model: ModelBuild, sources: list[Path], gen_dir: Path,
                   platform: Platform, out: Path) -> bool:
    """One shared library of the model for the platform, from the given (listed) sources, with
    config's compiler and flags (linux64), aarch64-linux-gnu-gcc and the same flags (aarch64-linux)
    or mingw-w64 (win64). True when it was compiled, False when the one there was up to date
    (tools/buildcache.py)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    compiled = binary_sources(sources, model.needs_cvode)
    includes = [f"-I{d}" for d in [gen_dir, *model.source_dirs, config.fmi_include]]
    if platform is LINUX64:
        link = ["-lm"]
        if model.needs_cvode:
            cvode_includes, archives = toolchain.cvode_flags()
            includes += cvode_includes
            # static CVODE, its symbols kept private so an importer's own SUNDIALS cannot clash
            link = ["-Wl,--exclude-libs,ALL", *archives, "-lm"]
        return config.run([config.cc, *config.cflags, "-shared", "-Wl,--no-undefined", *includes,
                           *map(str, compiled), "-o", str(out), *link])
    gcc = cross.compiler(platform.target)
    if gcc is None:
        raise PortabilityError(f"{platform.target.prefix}gcc not found: run scripts/setup-cross.sh")
    if platform is AARCH64_LINUX:
        # as linux64: glibc and GNU ld, static CVODE with its symbols kept private
        link = ["-lm"]
        if model.needs_cvode:
            sundials_include, archives = cross.sundials_aarch64_linux()
            includes.append(f"-I{sundials_include}")
            link = ["-Wl,--exclude-libs,ALL", *map(str, archives), "-lm"]
        return config.run([gcc, *config.cflags, "-shared", "-Wl,--no-undefined", *includes, *map(str, compiled),
                           "-o", str(out), *link])
    # no PE timestamp, a fixed image base, no symbols: builds stay byte-identical wherever the tree is
    link = ["-static-libgcc", "-Wl,--no-insert-timestamp,--disable-auto-image-base", "-s"]
    if model.needs_cvode:
        sundials_include, archives = cross.sundials_win64()
        includes.append(f"-I{sundials_include}")
        link += map(str, archives)
    link.append("-lm")
    return config.run([gcc, *WIN_CFLAGS, "-shared", "-Wl,--no-undefined", *includes, *map(str, compiled), "-o",
                       str(out), *link])


# the FMI 2.0 names that the models' documentation templates use, and their FMI 3.0 counterparts
FMI3_NAMES = {"fmi2DoStep": "fmi3DoStep", "fmi2SetupExperiment": "fmi3EnterInitializationMode",
              "fmi2ExitInitializationMode": "fmi3ExitInitializationMode", "fmi2Error": "fmi3Error",
              "fmi2Reset": "fmi3Reset", "FMI 2.0": "FMI 3.0"}


def fmi3_documentation(model, parsed) -> str:
    """The model's documentation page, its prose with the API names of FMI 3.0 (the variable
    table, generated from the XML, stays as it is)."""
    def rename(text: str) -> str:
        for fmi2, fmi3 in FMI3_NAMES.items():
            text = text.replace(fmi2, fmi3)
        return text
    table = docgen.variable_table(parsed, model.xml)
    head, tail = docgen.render(model.doc_template, parsed, model.xml).split(table, 1)
    return rename(head) + table + rename(tail)


def _check(config: BuildConfig, binary: Path, platform: Platform, api: str) -> None:
    if platform is LINUX64:
        toolchain.check_binary(config, binary, api=api)
    elif platform is AARCH64_LINUX:
        cross.check_aarch64_so(binary, api)
    else:
        cross.check_dll(binary, api)


def build_model(config: BuildConfig, model: ModelBuild, parsed, sources: list[Path], gen_dir: Path,
                targets: list[Platform]) -> list[tuple[str, bytes]]:
    """Windows binary of the FMI 2.0 FMU (returned as archive entries for fmu_build.write_fmu) and the
    whole FMI 3.0 FMU of the model (written to dist/fmi3/)."""
    extra = []
    for platform in targets:
        if platform is LINUX64 or not platform.in_fmi2:
            continue  # fmu_build.compile_model made linux64; FMI 2.0 has no name for the others
        dll = config.build_dir / model.identifier / "binaries" / platform.name / f"{model.identifier}{platform.suffix}"
        # config.run has said "up to date" when the one there was reused: say "compiled" only when it ran
        if compile_binary(config, model, sources, gen_dir, platform, dll):
            config.say(f"{model.identifier}: compiled {config.shown(dll)}")
        _check(config, dll, platform, "fmi2")
        extra.append((f"binaries/{platform.name}/{dll.name}", dll.read_bytes()))
    write_fmi3(config, model, parsed, gen_dir, targets)
    return extra


def write_fmi3(config: BuildConfig, model: ModelBuild, parsed, gen_dir: Path, targets: list[Platform]) -> Path:
    model3 = fmi3_model(config, model)
    work = config.build_dir / "fmi3" / model.identifier
    sources = model3.sources(gen_dir)
    names = [p.name for p in sources]
    xml = fmi3_description.model_description(model.xml)
    (work).mkdir(parents=True, exist_ok=True)
    (work / "modelDescription.xml").write_text(xml)
    entries: list[tuple[str, bytes]] = [("modelDescription.xml", xml.encode())]
    for platform in targets:
        binary = work / "binaries" / platform.fmi3_folder / f"{model.identifier}{platform.suffix}"
        compile_binary(config, model3, sources, gen_dir, platform, binary)
        _check(config, binary, platform, "fmi3")
        entries.append((f"binaries/{platform.fmi3_folder}/{binary.name}", binary.read_bytes()))
    description = ("a source build has the default Co-Simulation integrator, ode_explicit.c (Dormand-Prince "
                   "5(4)); integrator = 2 (SUNDIALS CVODE) is in the binaries of the FMU only"
                   if model.needs_cvode else None)
    entries.append(("sources/buildDescription.xml",
                    fmi3_description.build_description(model.identifier, names, description).encode()))
    entries += [(f"sources/{p.name}", p.read_bytes()) for p in [*sources, *headers_of(model3, gen_dir)]]
    entries.append(("documentation/index.html", fmi3_documentation(model, parsed).encode()))
    if model.needs_cvode:
        entries += [(f"documentation/licenses/{name}", text) for name, text in docgen.sundials_license()]
    fmu = config.dist / "fmi3" / f"{model.identifier}.fmu"
    write_zip(fmu, entries)
    config.say(f"{model.identifier}: packaged {config.shown(fmu)} (FMI 3.0, "
              f"{', '.join(p.fmi3_folder for p in targets)}, {len(entries)} files, {fmu.stat().st_size} bytes)")
    return fmu
