"""The tables of docs/variables.md, generated from each model's modelDescription.xml
(build.MODELS): the capability flags of every model's interfaces, and every variable of every
model with its value reference, causality, variability, type, unit, start value and
description, as the FMU declares them.

    python tools/variable_tables.py           rewrite docs/variables.md between its markers
    python tools/variable_tables.py --check   exit 1 when the page is not what the XMLs give

tests/test_docs_figures.py runs the check: the page cannot drift from the model descriptions.
"""

from __future__ import annotations

import argparse
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "variables.md"
BEGIN, END = "<!-- variables:begin -->", "<!-- variables:end -->"
TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration")


def _cell(text: str) -> str:
    """A table cell: pipes escaped, no line breaks."""
    return " ".join(text.split()).replace("|", "\\|")


def model_table(xml: Path) -> list[str]:
    """The section of one model: its name, description, interfaces and one row per variable."""
    root = ET.parse(xml).getroot()
    identifier = root.get("modelName")
    interfaces = [label for tag, label in (("ModelExchange", "Model Exchange"), ("CoSimulation", "Co-Simulation"))
                  if root.find(tag) is not None]
    enums = {t.get("name"): ", ".join(f"{i.get('value')} = `{i.get('name')}`" for i in t.iter("Item"))
             for t in root.iter("SimpleType") if t.find("Enumeration") is not None}
    variables = root.find("ModelVariables")
    lines = [f"## {identifier}", "",
             f"{_cell(root.get('description', ''))}. FMI 2.0 {' and '.join(interfaces)} "
             f"(`{xml.relative_to(ROOT).as_posix()}`); {len(variables)} variables.", "",
             "| name | vr | causality | variability | type | unit | start | description |",
             "|---|---:|---|---|---|---|---|---|"]
    for v in variables:
        typed = next(child for child in v if child.tag in TYPES)
        kind = typed.tag
        if kind == "Enumeration":
            kind = f"Enumeration `{typed.get('declaredType')}` ({enums.get(typed.get('declaredType'), '')})"
        unit = typed.get("unit", "")
        start = typed.get("start", "")
        causality = v.get("causality", "local")
        variability = v.get("variability", "continuous")
        extra = []
        if v.get("initial"):
            extra.append(f"initial {v.get('initial')}")
        if typed.get("derivative"):
            derivative_of = variables[int(typed.get("derivative")) - 1].get("name")
            extra.append(f"derivative of `{derivative_of}`")
        description = _cell(v.get("description", "")) + (f" ({'; '.join(extra)})" if extra else "")
        lines.append(f"| `{v.get('name')}` | {v.get('valueReference')} | {causality} | {variability} | {kind} | "
                     f"{unit} | {start} | {description} |")
    return lines + [""]


CAPABILITIES = ("canGetAndSetFMUstate", "canSerializeFMUstate", "providesDirectionalDerivative",
                "canHandleVariableCommunicationStepSize", "canInterpolateInputs", "maxOutputDerivativeOrder",
                "canRunAsynchronuously", "completedIntegratorStepNotNeeded")


def capabilities_table(xmls: list[Path]) -> list[str]:
    """One column per model and interface (CartPole ME, CartPole CS, ...), one row per FMI 2.0 flag."""
    columns = []
    for xml in xmls:
        root = ET.parse(xml).getroot()
        for tag, short in (("ModelExchange", "ME"), ("CoSimulation", "CS")):
            element = root.find(tag)
            if element is not None:
                events = root.get("numberOfEventIndicators", "0")
                columns.append((f"{root.get('modelName')} {short}", element, events))
    lines = ["## Capabilities (FMI 2.0)", "",
             "| flag | " + " | ".join(name for name, _, _ in columns) + " |",
             "|---|" + "---|" * len(columns)]
    for flag in CAPABILITIES:
        lines.append(f"| `{flag}` | " + " | ".join(e.get(flag, "") for _, e, _ in columns) + " |")
    lines.append("| `numberOfEventIndicators` | " + " | ".join(n for _, _, n in columns) + " |")
    return lines + ["", "The FMI 3.0 FMUs declare the same under their FMI 3.0 names (`canGetAndSetFMUState`, "
                    "`canSerializeFMUState`, `providesDirectionalDerivatives`); the plants also "
                    "`providesAdjointDerivatives`.", ""]


def tables() -> str:
    """The capabilities, then every model's section, in build.MODELS' order."""
    sys.path.insert(0, str(ROOT))
    import build  # noqa: E402  (build.MODELS: each model's XML)

    lines = capabilities_table([model.xml for model in build.MODELS])
    for model in build.MODELS:
        lines += model_table(model.xml)
    return "\n".join(lines).rstrip()


def page_with_tables(text: str) -> str:
    if BEGIN not in text or END not in text:
        raise ValueError(f"{PAGE.relative_to(ROOT)} has no {BEGIN} ... {END} block")
    block = f"{BEGIN}\n{tables()}\n{END}"
    return re.sub(re.escape(BEGIN) + r".*?" + re.escape(END), lambda _: block, text, flags=re.S)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="only compare; exit 1 when the page is stale")
    args = parser.parse_args(argv)
    text = PAGE.read_text()
    wanted = page_with_tables(text)
    if args.check:
        if wanted != text:
            print(f"{PAGE.relative_to(ROOT)} is stale: run python tools/variable_tables.py", file=sys.stderr)
            return 1
        return 0
    PAGE.write_text(wanted)
    print(f"wrote {PAGE.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
