#!/usr/bin/env python3
"""Build the FMUs of this project into dist/.

    python build.py            build dist/CartPole.fmu (and the test library)
    python build.py --clean    remove build/ and dist/ first
    python build.py bench      benchmarks (tools/bench.py; --json, --no-docs, --render): docs/benchmarks.md
    python build.py --platform win64   also the Windows binaries (mingw-w64; tools/fmi3_packaging.py)
    python build.py --sanitize         ASan + UBSan FMUs into dist/sanitize/ (--sanitize=thread: TSan,
                                       dist/tsan/); dist/*.fmu untouched (tools/hardening.py)
    python build.py fuzz --seconds N   build and run the libFuzzer harness tests/fuzz/ (tools/hardening.py)

Each model is compiled from the C files of its source folders (MODELS; the packaged
modelDescription.xml lists them as <SourceFiles>, docs/model_descriptions.md), against C
tables that tools/codegen.py generates from its XML, with the FMI 2.0 headers shipped by fmpy. CVODE is linked statically from
the system's SUNDIALS (Debian: libsundials-dev), so the FMU needs only libc and
libm at run time. Running it twice gives the same FMU, byte for byte; a run compiles only the
binaries whose sources, headers, generated tables, flags or compiler changed (tools/buildcache.py),
and packages every FMU again.

tools/fmi3_packaging.py adds, per model, the FMI 3.0 FMU (dist/fmi3/) and the win64 binaries
(cross-compiled when x86_64-w64-mingw32-gcc is installed, or required by --platform win64).
A source build compiles ode_cvode_unavailable.c, standing in for CVODE; the binaries are
compiled with ode_cvode.c in its place (fmi3_packaging.binary_sources).
Then each closed loop of cartpole_fmu/loops.py becomes dist/<name>.ssp (cartpole_fmu/ssp_writer.py), and that
SSP one Co-Simulation FMU, dist/<name>.fmu (the container of fmu-manipulation-toolbox:
tools/container_fmu.py).

This file says what is built (MODELS, the loops) and reads the command line; the steps are in
tools/, and each receives one BuildConfig (tools/buildconfig.py): the models, the folders, the
compiler and its flags, and how to run a command and report it.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

from cartpole_fmu import loops  # the closed loops: cartpole_fmu/loops.py
from cartpole_fmu import ssp  # SSP files: cartpole_fmu/ssp.py reads and checks them
from cartpole_fmu import ssp_writer  # ... cartpole_fmu/ssp_writer.py packages the loops

ROOT = Path(__file__).resolve().parent
# the build's own steps, tools/, are modules of this script and not of the installed package:
# they are found on the path of the checkout they build (cartpole_fmu/ is found beside this file)
sys.path.insert(0, str(ROOT / "tools"))
import codegen  # noqa: E402
import container_fmu  # noqa: E402  (each loop as one FMU: tools/container_fmu.py)
import cross  # noqa: E402  (mingw-w64, the SUNDIALS cross build: tools/cross.py)
import fmu_build  # noqa: E402  (compile, check and package one model: tools/fmu_build.py)
import hardening  # noqa: E402  (--sanitize, fuzz, the C driver: tools/hardening.py)
import fmi3_packaging  # noqa: E402  (FMI 3.0 FMUs, win64 binaries: tools/fmi3_packaging.py)
import toolchain  # noqa: E402  (compiler, FMI headers, SUNDIALS: tools/toolchain.py)
from buildconfig import BuildConfig, BuildError, ModelBuild, say  # noqa: E402

BUILD = ROOT / "build"
DIST = ROOT / "dist"
SRC = ROOT / "fmu_src"

MODELS = [
    ModelBuild(
        identifier="CartPole",
        xml=ROOT / "modelDescription.xml",
        source_dirs=[SRC / "framework", SRC / "fmi2", SRC / "mechanics", SRC / "chain_plant", SRC / "plant_rules",
                     SRC / "cartpole"],
        doc_template=SRC / "cartpole" / "documentation.html",
        chain=("cartpole_chain.c", "mechanics_shim.c"),
    ),
    ModelBuild(
        identifier="CartPoleController",
        xml=SRC / "controller" / "modelDescription.xml",
        source_dirs=[SRC / "framework", SRC / "fmi2", SRC / "lqr", SRC / "mechanics", SRC / "control",
                     SRC / "plant_rules", SRC / "controller"],
        doc_template=SRC / "controller" / "documentation.html",
        needs_cvode=False,
    ),
    ModelBuild(
        identifier="CartDoublePole",
        xml=SRC / "cartdoublepole" / "modelDescription.xml",
        source_dirs=[SRC / "framework", SRC / "fmi2", SRC / "mechanics", SRC / "chain_plant", SRC / "plant_rules",
                     SRC / "cartdoublepole"],
        doc_template=SRC / "cartdoublepole" / "documentation.html",
        chain=("cartdoublepole_chain.c", "cartdoublepole_shim.c"),
    ),
    ModelBuild(
        identifier="CartDoublePoleController",
        xml=SRC / "cartdoublepole_controller" / "modelDescription.xml",
        source_dirs=[SRC / "framework", SRC / "fmi2", SRC / "lqr", SRC / "mechanics", SRC / "control",
                     SRC / "plant_rules", SRC / "cartdoublepole_controller"],
        doc_template=SRC / "cartdoublepole_controller" / "documentation.html",
        needs_cvode=False,
    ),
]


def configure() -> BuildConfig:
    """This build's configuration: the models, the closed loops, the compiler and FMI headers found
    on this machine (BuildError when one is missing), build/ and dist/."""
    return BuildConfig(models=tuple(MODELS), loops=tuple(loops.LOOPS), cc=toolchain.compiler(),
                       fmi_include=toolchain.fmi_headers(), root=ROOT, build_dir=BUILD, dist=DIST, src=SRC)


def build_all(config: BuildConfig, targets: list[fmi3_packaging.Platform]) -> None:
    """Every model's FMUs (FMI 2.0 with the binaries of `targets`, FMI 3.0), the closed loops, the
    test library and the C test driver."""
    for model in config.models:
        parsed, binary, sources, gen_dir = fmu_build.compile_model(config, model)
        # win64 binaries, and the FMI 3.0 FMU in dist/fmi3/ (tools/fmi3_packaging.py)
        extra = fmi3_packaging.build_model(config, model, parsed, sources, gen_dir, targets)
        fmu_build.write_fmu(config, model, parsed, binary, sources, gen_dir, extra=extra)
    for loop in config.loops:
        config.say(f"closed loop: packaged {config.shown(ssp_writer.build_ssp(loop, config.dist))}")
        work = config.build_dir / "container"
        fresh = container_fmu.up_to_date(loop, config.dist, work)
        container = container_fmu.build_container(loop, config.dist, work)
        config.say(f"closed loop: {'up to date' if fresh else 'packaged'} {config.shown(container)} (one FMU)")
    fmu_build.build_test_library(config)
    hardening.build_driver(config)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["bench"]:  # benchmarks: see tools/bench.py
        import bench
        return bench.main(argv[1:], build_all=lambda: main([]), configure=configure)
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("target", nargs="?", choices=["fmu", "fuzz", "bench"], default="fmu",
                        help="fmu (default): the FMUs; fuzz: build and run the libFuzzer harness "
                             "(tools/hardening.py); bench: the benchmarks (tools/bench.py, see build.py bench --help)")
    parser.add_argument("--clean", action="store_true", help="remove build/ and dist/ first")
    hardening.add_arguments(parser)
    fmi3_packaging.add_arguments(parser)
    args = parser.parse_args(argv)
    if args.target == "bench":  # only reached with options before it: bench takes its own
        parser.error("bench takes its own options: python build.py bench [--json PATH] [--no-docs] ...")
    try:
        if args.clean:
            shutil.rmtree(BUILD, ignore_errors=True)
            shutil.rmtree(DIST, ignore_errors=True)
            say("removed build/ and dist/")
        config = configure()
        if hardening.requested(args):  # --sanitize, fuzz: see tools/hardening.py
            return hardening.main(args, config)
        build_all(config, fmi3_packaging.platforms(args))
    except (BuildError, codegen.ModelDescriptionError, ssp.SspError, fmi3_packaging.PortabilityError,
            cross.CrossError) as e:
        print(f"[build] error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
