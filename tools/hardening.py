"""Hardened builds and robustness tools of the FMUs (issue 7), called by build.py with its
BuildConfig (tools/buildconfig.py).

    python build.py                     also builds build/test/fmu_driver (tests/c/fmu_driver.c)
    python build.py --sanitize          dist/sanitize/*.fmu with ASan + UBSan (and a sanitized
                                        build/sanitize/test/{libmechanics.so,fmu_driver}); dist/*.fmu
                                        is left as it is
    python build.py --sanitize=thread   the same with TSan into dist/tsan/, build/tsan/
    python build.py fuzz --seconds N    build the libFuzzer harnesses of HARNESSES (clang) and their
                                        libFuzzer-free replay builds (cc), replay each one's seed corpus
                                        and regressions, then fuzz each for its share of N seconds; fails
                                        on any crash, sanitizer report, leak or timeout
    ... fuzz --harness fmi3 --seconds N one harness only, for all N seconds (fmi2, fmi3, controller,
                                        double_controller)
    ... fuzz --integrator portable      the same with the sources of source builds (no CVODE)

The sanitized FMUs need their runtimes (libasan, libubsan or libtsan), which the
binary check allows for those variants only. A process that loads them without
being sanitized itself (python, for FMPy) must preload the runtime:
scripts/test-sanitize.sh shows how.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import codegen
import fmi3_description
import fmi3_packaging
import fmu_build
import toolchain
from buildconfig import BuildConfig, BuildError

from cartpole_fmu import ssp_writer

ROOT = Path(__file__).resolve().parents[1]
DRIVER_SOURCE = ROOT / "tests" / "c" / "fmu_driver.c"   # main; its groups and what they share beside it
DRIVER_SOURCES = [DRIVER_SOURCE, *sorted(DRIVER_SOURCE.parent.glob("fmu_driver_*.c"))]
FUZZ_DIR = ROOT / "tests" / "fuzz"
FUZZ_REPLAY_MAIN = FUZZ_DIR / "replay_main.c"

@dataclass(frozen=True)
class Harness:
    """A libFuzzer harness: its source, the model and FMI version it drives, its inputs and
    its share of the fuzz time of `build.py fuzz` without --harness."""
    name: str
    source: Path
    model: str       # model identifier
    api: str         # "fmi2" or "fmi3": the FMI layer it is linked with
    corpus: Path
    regressions: Path
    share: float


# The harnesses know a model only from what the build generates for it (fuzz_fmi2.c: its variable
# table; fuzz_fmi3.c: the -D flags of _fmi3_defines), so any model of the build can be fuzzed; each
# listed here has its seed corpus and regression inputs (tests/fuzz/make_corpus.py).
HARNESSES = {h.name: h for h in [
    Harness("fmi2", FUZZ_DIR / "fuzz_fmi2.c", "CartPole", "fmi2", FUZZ_DIR / "corpus", FUZZ_DIR / "regressions",
            0.35),
    Harness("fmi3", FUZZ_DIR / "fuzz_fmi3.c", "CartPole", "fmi3", FUZZ_DIR / "fmi3" / "corpus",
            FUZZ_DIR / "fmi3" / "regressions", 0.35),
    Harness("controller", FUZZ_DIR / "fuzz_fmi2.c", "CartPoleController", "fmi2", FUZZ_DIR / "controller" / "corpus",
            FUZZ_DIR / "controller" / "regressions", 0.15),
    Harness("double_controller", FUZZ_DIR / "fuzz_fmi2.c", "CartDoublePoleController", "fmi2",
            FUZZ_DIR / "double_controller" / "corpus", FUZZ_DIR / "double_controller" / "regressions", 0.15),
]}
# the FMI 2.0 harness of CartPole, as before there were several
FUZZ_HARNESS = HARNESSES["fmi2"].source
FUZZ_CORPUS = HARNESSES["fmi2"].corpus
FUZZ_REGRESSIONS = HARNESSES["fmi2"].regressions

COMMON_SANITIZE = ["-g", "-O1", "-fno-omit-frame-pointer"]
# kind -> (folder under build/ and dist/, compiler flags, runtime libraries the binaries may need)
VARIANTS = {
    "address": ("sanitize", ["-fsanitize=address,undefined", "-fno-sanitize-recover=all", *COMMON_SANITIZE],
                ["libasan.so", "libubsan.so"]),
    "thread": ("tsan", ["-fsanitize=thread", *COMMON_SANITIZE], ["libtsan.so"]),
}
FUZZ_FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-g", "-O1", "-fno-omit-frame-pointer",
              "-fsanitize=address,undefined", "-fno-sanitize-recover=all"]
FUZZ_TIMEOUT_SECONDS = 20      # one input; the FMU bounds each doStep by its integrators' maximum step count
FUZZ_MAX_LEN = 1024


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of --sanitize and of the target fuzz (build.py declares the targets)."""
    parser.add_argument("--sanitize", nargs="?", const="address", choices=sorted(VARIANTS),
                        help="build sanitized FMUs into dist/sanitize/ (address: ASan+UBSan, the default) "
                             "or dist/tsan/ (thread)")
    parser.add_argument("--seconds", type=int, default=60, help="fuzz: how long to fuzz (0: build and replay only)")
    parser.add_argument("--harness", choices=[*HARNESSES, "all"], default="all",
                        help="fuzz: the harness (all: each for its share of --seconds)")
    parser.add_argument("--coverage", action="store_true",
                        help="fuzz: afterwards, print the line coverage of the FMU's sources by the inputs (gcov)")
    parser.add_argument("--integrator", choices=INTEGRATORS, default="cvode",
                        help="fuzz: the sources (cvode: as the binaries, CVODE for integrator = 2; portable: as "
                             "source builds, without CVODE)")


def requested(args: argparse.Namespace) -> bool:
    return args.target == "fuzz" or args.sanitize is not None


def main(args: argparse.Namespace, config: BuildConfig) -> int:
    if args.target == "fuzz":
        names = list(HARNESSES) if args.harness == "all" else [args.harness]
        for name in names:
            share = 1.0 if len(names) == 1 else HARNESSES[name].share
            fuzz(config, round(args.seconds * share), args.integrator, HARNESSES[name])
        for name in names if args.coverage else []:
            for source, (percent, lines) in coverage(config, HARNESSES[name], args.integrator).items():
                config.say(f"coverage {name}: {source} {percent:.1f} % of {lines} lines")
        return 0
    build_variant(config, args.sanitize)
    return 0


def variant_dirs(kind: str = "address") -> tuple[Path, Path]:
    """(build folder, dist folder) of a sanitized variant."""
    folder = VARIANTS[kind][0]
    return ROOT / "build" / folder, ROOT / "dist" / folder


def runtime_sonames(cc: str, libraries: list[str]) -> set[str]:
    """The sonames (libasan.so.8, ...) of the compiler's sanitizer runtimes."""
    names = set()
    for lib in libraries:
        path = subprocess.run([cc, f"-print-file-name={lib}"], capture_output=True, text=True).stdout.strip()
        dynamic = subprocess.run(["readelf", "-d", path], capture_output=True, text=True).stdout
        match = re.search(r"\(SONAME\)\s+Library soname: \[([^\]]+)\]", dynamic)
        if not match:
            raise RuntimeError(f"{cc} has no sanitizer runtime {lib} (Debian: it comes with gcc, "
                               "package libasan8 / libubsan1 / libtsan2)")
        names.add(match.group(1))
    return names


def sanitize_cflags(config: BuildConfig, kind: str) -> tuple[str, ...]:
    return (*(f for f in config.cflags if not f.startswith("-O")), *VARIANTS[kind][1])


def build_variant(config: BuildConfig, kind: str) -> Path:
    """The FMUs (FMI 2.0, and FMI 3.0 for linux64), the closed loops, the test library and the
    driver, all compiled with the sanitizers of `kind`: config with this variant's folders, flags
    and allowed runtimes."""
    build_root, dist = variant_dirs(kind)
    try:
        allowed = config.allowed_libs | runtime_sonames(config.cc, VARIANTS[kind][2])
    except RuntimeError as e:
        raise BuildError(str(e))
    variant = config.variant(build_dir=build_root, dist=dist, cflags=sanitize_cflags(config, kind),
                             allowed_libs=allowed)
    variant.say(f"sanitized build ({kind}): {' '.join(VARIANTS[kind][1])}")
    for model in variant.models:
        parsed, binary, sources, gen_dir = fmu_build.compile_model(variant, model)
        fmu_build.write_fmu(variant, model, parsed, binary, sources, gen_dir)
        # the FMI 3.0 FMU (linux64) into dist/<variant>/fmi3/
        fmi3_packaging.write_fmi3(variant, model, parsed, gen_dir, [fmi3_packaging.LINUX64])
    for loop in variant.loops:
        variant.say(f"closed loop: packaged {variant.shown(ssp_writer.build_ssp(loop, dist))}")
    fmu_build.build_test_library(variant)
    build_driver(variant)   # the variant's flags carry the sanitizers
    return dist


def build_driver(config: BuildConfig, out: Path | None = None, extra: list[str] = ()) -> Path:
    """tests/c/fmu_driver.c, the C test driver that dlopen()s CartPole.so (config.build_dir/test/
    fmu_driver by default). It takes the value references from the CartPole tables generated
    under config.build_dir and the GUID from the XML."""
    out = out or config.build_dir / "test" / "fmu_driver"
    out.parent.mkdir(parents=True, exist_ok=True)
    model = config.model("CartPole")
    gen_dir = config.build_dir / model.identifier / "gen"
    if not (gen_dir / "model_variables.h").exists():
        codegen.generate(model.xml, gen_dir)
    guid = codegen.parse(model.xml).guid
    flags = [f for f in config.cflags if f not in ("-fPIC", "-fvisibility=hidden")]
    if extra:
        flags = [f for f in flags if not f.startswith("-O")]
    config.run([config.cc, *flags, *extra, f"-I{config.fmi_include}", f"-I{gen_dir}", f'-DCARTPOLE_GUID="{guid}"',
                *map(str, DRIVER_SOURCES), "-o", str(out), "-ldl", "-lpthread", "-lm"])
    config.say(f"test driver: {config.shown(out)}")
    return out


# ---- fuzzing ----

# the sources fuzzed: those of the shipped binaries ("cvode": CVODE linked in, for
# integrator = 2) or those a source build compiles ("portable": CVODE's stand-in). Both lower
# the integrators' limit of internal steps per doStep from the FMU's 500 000 to FUZZ_MAX_STEPS:
# the same failure path, reached in milliseconds instead of seconds (tests/c/fmu_driver.c checks
# the real limit once)
INTEGRATORS = ("cvode", "portable")
FUZZ_MAX_STEPS = 10000


def fuzz_dir(integrator: str = "cvode") -> Path:
    return ROOT / "build" / ("fuzz" if integrator == "cvode" else f"fuzz-{integrator}")


def _fmi3_defines(model) -> list[str]:
    """What fuzz_fmi3.c knows of the model, from its FMI 3.0 model description: the
    instantiation token, the identifier, the number of continuous states, and one letter
    per value reference (the legend is in fuzz_fmi3.c)."""
    root = ET.fromstring(fmi3_description.model_description(model.xml))
    kinds = {}
    for v in root.find("ModelVariables"):
        letter = {"Int64": "e", "Enumeration": "e", "Int32": "i", "Boolean": "b"}.get(v.tag)
        if v.tag == "Float64":
            letter = {"parameter": "p", "input": "u", "independent": "t"}.get(v.get("causality"), "f")
        if letter is None:
            raise BuildError(f"fuzz_fmi3.c knows no {v.tag} variables ({v.get('name')})")
        kinds[int(v.get("valueReference"))] = letter
    if sorted(kinds) != list(range(len(kinds))):
        raise BuildError("fuzz_fmi3.c expects the value references 0 .. n - 1")
    states = len(root.findall("ModelStructure/ContinuousStateDerivative"))
    letters = "".join(kinds[k] for k in sorted(kinds))
    return [f'-DFUZZ_TOKEN="{root.get("instantiationToken")}"', f'-DFUZZ_IDENTIFIER="{model.identifier}"',
            f"-DFUZZ_STATES={states}", f'-DFUZZ_VARIABLES="{letters}"']


def _harness_sources(config: BuildConfig, harness: Harness, integrator: str) -> tuple[list[Path], list[str], list[str]]:
    """The C sources of the harness's model and FMI layer (with freshly generated tables),
    compiler flags, link arguments."""
    model = config.model(harness.model)
    gen_dir = fuzz_dir(integrator) / "gen" / model.identifier
    codegen.generate(model.xml, gen_dir)
    includes, link = [], ["-lm"]
    if harness.api == "fmi3":
        model = fmi3_packaging.fmi3_model(config, model)
        includes = _fmi3_defines(model)
        link.insert(0, "-Wl,--wrap=calloc")  # fuzz_fmi3.c's failing calloc: FMI 3.0 has no allocator callbacks
    sources = model.sources(gen_dir)
    includes += [*(f"-I{d}" for d in [gen_dir, *model.source_dirs, config.fmi_include, FUZZ_DIR]),
                 f"-DODE_MAX_STEPS_PER_CALL={FUZZ_MAX_STEPS}L"]
    if integrator == "portable" or not model.needs_cvode:
        return sources, includes, link
    # what the shipped binary compiles: CVODE in place of the stand-in of a source build
    sources = fmi3_packaging.binary_sources(sources, model.needs_cvode)
    sundials_include, archives = toolchain.sundials()
    if sundials_include != Path("/usr/include"):
        includes.append(f"-I{sundials_include}")
    return sources, includes, [*map(str, archives), *link]


def clang() -> str | None:
    for name in (os.environ.get("FUZZ_CC"), "clang", "clang-16", "clang-15", "clang-14"):
        if name and shutil.which(name):
            return name
    return None


def build_fuzzer(config: BuildConfig, integrator: str = "cvode", harness: Harness = HARNESSES["fmi2"]) -> Path:
    """build/fuzz/fuzz_<harness>: libFuzzer + ASan + UBSan, the model's sources linked in."""
    cc = clang()
    if cc is None:
        raise BuildError("clang not found: the fuzzer needs it (Debian: apt-get install clang "
                               "libclang-rt-14-dev; scripts/test-sanitize.sh installs them)")
    sources, flags, link = _harness_sources(config, harness, integrator)
    out = fuzz_dir(integrator) / f"fuzz_{harness.name}"
    config.run([cc, *FUZZ_FLAGS, "-fsanitize=fuzzer", *flags, str(harness.source), *map(str, sources), "-o",
               str(out), *link])
    config.say(f"fuzzer: {out.relative_to(ROOT)} ({cc}, {integrator})")
    return out


def build_replay(config: BuildConfig, integrator: str = "cvode", harness: Harness = HARNESSES["fmi2"],
                 extra: list[str] = (), out: Path | None = None) -> Path:
    """build/fuzz/fuzz_<harness>_replay: the harness without libFuzzer (a plain main that
    runs the given inputs once), ASan + UBSan (or `extra` flags, e.g. --coverage, in their
    place), with the system compiler: replays need no clang."""
    sources, flags, link = _harness_sources(config, harness, integrator)
    out = out or fuzz_dir(integrator) / f"fuzz_{harness.name}_replay"
    base = [f for f in FUZZ_FLAGS if not f.startswith("-fsanitize")] if extra else FUZZ_FLAGS
    config.run([config.cc, *base, *extra, *flags, str(harness.source), str(FUZZ_REPLAY_MAIN), *map(str, sources), "-o",
               str(out), *link])
    config.say(f"fuzz replay: {out.relative_to(ROOT)} ({config.cc}, {integrator})")
    return out


def sanitizer_env(base: dict[str, str] | None = None) -> dict[str, str]:
    """Environment for running sanitized executables: reports are fatal and symbolized."""
    env = dict(os.environ if base is None else base)
    env.pop("LD_PRELOAD", None)
    env["ASAN_OPTIONS"] = "abort_on_error=1:detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=1"
    env["UBSAN_OPTIONS"] = "halt_on_error=1:abort_on_error=1:print_stacktrace=1"
    return env


def python_sanitizer_env(cc: str = "cc", reports: Path | None = None,
                         base: dict[str, str] | None = None) -> dict[str, str]:
    """Environment for a python process that loads sanitized FMUs (FMPy, ctypes): the ASan
    runtime preloaded (and libstdc++, whose exceptions ASan must intercept from the start:
    libcosimpy throws), leak detection off (CPython keeps memory until exit by design),
    every report fatal (abort), and ASan's written to files under `reports` so that reports
    of child processes are seen too (gcc's libubsan ignores log_path: its reports go to
    stderr, and the abort fails the process). SEGV is left to the default handler: tests
    that provoke one on purpose (guard pages) keep working, and an unexpected one still
    kills the process. new/delete size checks are off: the FMUs are C (no operator new), and
    the one report they gave is a sized-delete mismatch inside Ecos's own C++ library
    (ecospy's libecosc.so, ecos_simulation_create_from_ssp), not in anything built here."""
    env = dict(os.environ if base is None else base)
    runtimes = [subprocess.run([cc, f"-print-file-name={lib}"], capture_output=True, text=True).stdout.strip()
                for lib in ("libasan.so", "libstdc++.so")]
    env["LD_PRELOAD"] = " ".join(runtimes)
    log = f":log_path={reports / 'asan'}" if reports else ""
    env["ASAN_OPTIONS"] = f"detect_leaks=0:abort_on_error=1:handle_segv=0:new_delete_type_mismatch=0{log}"
    log = f":log_path={reports / 'ubsan'}" if reports else ""
    env["UBSAN_OPTIONS"] = f"halt_on_error=1:abort_on_error=1:print_stacktrace=1{log}"
    return env


def run_sanitized(command: list[str], reports: Path) -> int:
    """Run command (the pytest suite) under python_sanitizer_env; fail when it fails or
    when any process it started wrote a sanitizer report."""
    shutil.rmtree(reports, ignore_errors=True)
    reports.mkdir(parents=True)
    cc = os.environ.get("CC", "cc")
    env = python_sanitizer_env(cc, reports)
    print(f"[sanitize] LD_PRELOAD={env['LD_PRELOAD']}\n[sanitize] ASAN_OPTIONS={env['ASAN_OPTIONS']}\n"
          f"[sanitize] UBSAN_OPTIONS={env['UBSAN_OPTIONS']}", flush=True)
    code = subprocess.run(command, env=env).returncode
    found = sorted(reports.iterdir())
    for report in found:
        print(f"[sanitize] report {report}:\n{report.read_text(errors='replace')}")
    if found:
        print(f"[sanitize] error: {len(found)} sanitizer report(s)")
        return code or 1
    if code != 0:
        print(f"[sanitize] error: exit code {code}{' (killed by signal %d)' % -code if code < 0 else ''}")
    return code


def replay(binary: Path, inputs: list[Path]) -> subprocess.CompletedProcess:
    return subprocess.run([str(binary), *map(str, inputs)], capture_output=True, text=True,
                          env=sanitizer_env(), timeout=600)


def fuzz(config: BuildConfig, seconds: int, integrator: str = "cvode",
         harness: Harness = HARNESSES["fmi2"]) -> int:
    replay_binary = build_replay(config, integrator, harness)
    result = replay(replay_binary, [harness.corpus, harness.regressions])
    print(result.stdout + result.stderr, end="")
    if result.returncode != 0:
        raise BuildError(f"{harness.name}: the seed corpus or a regression input fails (see above)")
    if seconds <= 0:
        return 0
    binary = build_fuzzer(config, integrator, harness)
    # the working corpus and the findings of each harness apart (fmi2's where they always were)
    work = fuzz_dir(integrator) / ("" if harness.name == "fmi2" else harness.name)
    corpus, artifacts = work / "corpus", work / "artifacts"
    corpus.mkdir(parents=True, exist_ok=True)
    artifacts.mkdir(parents=True, exist_ok=True)
    cmd = [str(binary), f"-max_total_time={seconds}", f"-timeout={FUZZ_TIMEOUT_SECONDS}",
           f"-max_len={FUZZ_MAX_LEN}", "-rss_limit_mb=2048", "-print_final_stats=1",
           f"-artifact_prefix={artifacts}/", str(corpus), str(harness.corpus), str(harness.regressions)]
    config.say(f"fuzzing {harness.name} for {seconds} s: {' '.join(cmd)}")
    env = sanitizer_env()
    start = time.monotonic()
    process = subprocess.run(cmd, capture_output=True, text=True, env=env)
    elapsed = time.monotonic() - start
    log = process.stdout + process.stderr
    (work / "fuzz.log").write_text(log)
    stats = summarize(log)
    config.say(f"fuzz {harness.name}: {elapsed:.0f} s, {stats}")
    if process.returncode != 0:
        print(log[-6000:])
        crashes = sorted(artifacts.iterdir())
        raise BuildError(
            f"the fuzzer {harness.name} failed (exit code {process.returncode}); inputs: "
            f"{', '.join(str(p.relative_to(ROOT)) for p in crashes) or 'none'}. Reproduce with "
            f"{replay_binary.relative_to(ROOT)} <input> (FUZZ_TRACE=1 prints the calls), fix, then add the "
            f"input to {harness.regressions.relative_to(ROOT)}/")
    return 0


def coverage(config: BuildConfig, harness: Harness, integrator: str = "cvode") -> dict[str, tuple[float, int]]:
    """Line coverage (gcov) of each FMU source of the harness by a replay of its seed corpus, its
    regressions and the corpus the fuzzer grew: {file name: (percent, lines)}. One process per
    input, so that an input that aborts loses only its own counts."""
    work = fuzz_dir(integrator) / "coverage" / harness.name
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    binary = build_replay(config, integrator, harness, extra=["--coverage", "-O0"], out=work / "replay")
    grown = fuzz_dir(integrator) / ("" if harness.name == "fmi2" else harness.name) / "corpus"
    inputs = [p for d in (harness.corpus, harness.regressions, grown) if d.is_dir() for p in sorted(d.iterdir())
              if p.is_file()]
    env = {k: v for k, v in os.environ.items() if k != "LD_PRELOAD"}
    for path in inputs:
        subprocess.run([str(binary), str(path)], cwd=work, capture_output=True, env=env, timeout=600)
    sources, _, _ = _harness_sources(config, harness, integrator)
    report = subprocess.run(["gcov", "-n", *(str(p) for p in sorted(work.glob("*.gcda")))], cwd=work,
                            capture_output=True, text=True).stdout
    names = {p.name for p in sources}
    found = {}
    for name, percent, lines in re.findall(r"File '[^']*?([^/']+)'\nLines executed:([\d.]+)% of (\d+)", report):
        if name in names:
            found[name] = (float(percent), int(lines))
    config.say(f"coverage {harness.name}: {len(inputs)} inputs replayed")
    return found


def summarize(log: str) -> str:
    """The figures libFuzzer prints: executions, rate, coverage, features, corpus."""
    last = [line for line in log.splitlines() if re.match(r"#\d+\s", line)]
    cov = re.findall(r"cov: (\d+)", log)
    ft = re.findall(r"ft: (\d+)", log)
    runs = re.search(r"stat::number_of_executed_units: (\d+)", log)
    rate = re.search(r"stat::average_exec_per_sec:\s+(\d+)", log)
    corpus = re.findall(r"corp: (\d+)/", log)
    parts = []
    if runs:
        parts.append(f"{runs.group(1)} executions")
    if rate:
        parts.append(f"{rate.group(1)} exec/s")
    if cov:
        parts.append(f"cov: {cov[-1]}")
    if ft:
        parts.append(f"ft: {ft[-1]}")
    if corpus:
        parts.append(f"corpus: {corpus[-1]} inputs")
    return ", ".join(parts) or (last[-1] if last else "no statistics")


if __name__ == "__main__":
    # python tools/hardening.py run-sanitized REPORTS_DIR -- COMMAND...: see run_sanitized
    import sys

    if len(sys.argv) >= 4 and sys.argv[1] == "run-sanitized" and sys.argv[3] == "--":
        sys.exit(run_sanitized(sys.argv[4:], Path(sys.argv[2]).resolve()))
    print("usage: python tools/hardening.py run-sanitized REPORTS_DIR -- COMMAND...", file=sys.stderr)
    sys.exit(2)
