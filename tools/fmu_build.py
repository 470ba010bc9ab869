"""The FMI 2.0 Linux build of one model, and the test library: generate the C tables from the
model's XML (tools/codegen.py), compile the model's sources (ModelBuild.sources) into
binaries/linux64/<id>.so (tools/fmi3_packaging.py: with CVODE in place of its stand-in), check the
binary (tools/toolchain.py), and package dist/<id>.fmu: the XML with the sources listed and its
generation date stamped (tools/provenance.py), the binaries, sources/, documentation/
(tools/docgen.py), written by the one zip writer (cartpole_fmu/archive.py)."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

import codegen
import docgen
import fmi3_packaging
import provenance
import toolchain
from cartpole_fmu.archive import write_zip
from buildconfig import BuildConfig, BuildError, ModelBuild


# an interface element of the repository's XML: empty, the build fills in its SourceFiles
_INTERFACE = re.compile(r"^([ \t]*)<(ModelExchange|CoSimulation)\b([^>]*?)\s*/>", re.M)


def packaged_description(xml: bytes, source_names: list[str]) -> bytes:
    """The model description as packaged: the repository's XML (bytes), each of its interface
    elements (ModelExchange, CoSimulation) listing the sources in <SourceFiles>; the rest byte
    for byte."""
    def listed(match: re.Match) -> str:
        indent, tag, attributes = match.groups()
        files = "".join(f'{indent}    <File name="{name}"/>\n' for name in source_names)
        return (f"{indent}<{tag}{attributes}>\n{indent}  <SourceFiles>\n{files}{indent}  </SourceFiles>\n"
                f"{indent}</{tag}>")
    text, count = _INTERFACE.subn(listed, xml.decode("utf-8"))
    root = ET.fromstring(text)
    interfaces = [e for e in (root.find("ModelExchange"), root.find("CoSimulation")) if e is not None]
    if count != len(interfaces) or any([f.get("name") for f in e.iter("File")] != source_names for e in interfaces):
        raise BuildError("modelDescription.xml: ModelExchange and CoSimulation must be empty elements "
                         "(<CoSimulation .../>): the build lists their SourceFiles")
    return text.encode("utf-8")


def compile_model(config: BuildConfig, model: ModelBuild) -> tuple[codegen.Model, Path, list[Path], Path]:
    """(parsed XML, linux64 binary, the listed sources, the generated tables' folder) of the model,
    built under config.build_dir/<id>/."""
    work = config.build_dir / model.identifier
    gen_dir = work / "gen"
    parsed = codegen.generate(model.xml, gen_dir)
    config.say(f"{model.identifier}: generated {config.shown(gen_dir)}/model_variables.[ch] from {model.xml.name}")
    sources = model.sources(gen_dir)
    binary = work / "binaries" / "linux64" / f"{model.identifier}.so"
    if fmi3_packaging.compile_binary(config, model, sources, gen_dir, fmi3_packaging.LINUX64, binary):
        config.say(f"{model.identifier}: compiled {len(sources)} sources into {config.shown(binary)}")
    toolchain.check_binary(config, binary)
    return parsed, binary, sources, gen_dir


def write_fmu(config: BuildConfig, model: ModelBuild, parsed: codegen.Model, binary: Path, sources: list[Path],
              gen_dir: Path, extra: list[tuple[str, bytes]] = ()) -> Path:
    """config.dist/<id>.fmu; `extra`: archive entries of other platforms' binaries."""
    fmu = config.dist / f"{model.identifier}.fmu"
    entries: list[tuple[str, bytes]] = [
        # the repository's XML with the sources listed and generationDateAndTime (the last commit's
        # date, tools/provenance.py)
        ("modelDescription.xml", provenance.stamp(packaged_description(model.xml.read_bytes(),
                                                                       [p.name for p in sources]))),
        (f"binaries/linux64/{model.identifier}.so", binary.read_bytes()),
        *extra,  # binaries of other platforms
    ]
    entries += [(f"sources/{p.name}", p.read_bytes()) for p in [*sources, *fmi3_packaging.headers_of(model, gen_dir)]]
    entries.append(("documentation/index.html", docgen.render(model.doc_template, parsed, model.xml).encode()))
    if model.needs_cvode:
        entries += [(f"documentation/licenses/{name}", text) for name, text in docgen.sundials_license()]
    write_zip(fmu, entries)
    config.say(f"{model.identifier}: packaged {config.shown(fmu)} ({len(entries)} files, {fmu.stat().st_size} bytes)")
    return fmu


def build_test_library(config: BuildConfig, out_dir: Path | None = None) -> Path:
    """The Newton-Euler unit and the models' chains (ModelBuild.chain) as a plain shared library,
    for ctypes tests (config.build_dir/test/libmechanics.so by default)."""
    out = (out_dir or config.build_dir / "test") / "libmechanics.so"
    out.parent.mkdir(parents=True, exist_ok=True)
    sources = [config.src / "mechanics" / "serial_chain.c", config.src / "mechanics" / "serial_chain_tangent.c",
               config.src / "chain_plant" / "chain_build.c"]
    includes = [f"-I{config.src / d}" for d in ("mechanics", "chain_plant", "framework")]
    for model in config.models:
        if model.chain:
            chain, shim = model.chain
            sources += [model.folder / chain, config.root / "tests" / "c" / shim]
            includes.append(f"-I{model.folder}")
    config.run([config.cc, *config.cflags, "-shared", "-Wl,--no-undefined", *includes, *map(str, sources), "-o",
                str(out), "-lm"])
    config.say(f"test library: {config.shown(out)}")
    return out
