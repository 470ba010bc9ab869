"""Generate the C variable table of a model from its modelDescription.xml.

The XML is the one source of truth for names, value references, causality,
variability, start values, continuous states and log categories. This module
turns it into two files the C code compiles against:

- ``model_variables.h``: one ``VR_<name>`` constant per variable;
- ``model_variables.c``: the ``FmuModelInfo`` table (see fmu_src/framework/fmu_model.h).

What is not typed by hand in the repository's XML is refused there: ``SourceFiles`` (the
build lists them in the packaged XML, tools/fmu_build.py) and ``<!-- index N -->`` comments
(a variable's index is its position; tools/model_structure.py checks the ModelStructure's
indices against the variable order and names the right ones). See docs/model_descriptions.md.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import model_structure

TYPES = ("Real", "Integer", "Boolean")
# FMI 2.0 Enumerations are Integers with named values: they share the Integer value references
# and storage (fmi2GetInteger), and FMI 3.0 reads them with fmi3GetInt64
STORAGE = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean"}

# FMI 2.0, section 2.2.7: the value of `initial` when the attribute is absent
DEFAULT_INITIAL = {
    ("parameter", "fixed"): "exact",
    ("parameter", "tunable"): "exact",
    ("calculatedParameter", "fixed"): "calculated",
    ("calculatedParameter", "tunable"): "calculated",
    ("output", "constant"): "exact",
    ("local", "constant"): "exact",
}


class ModelDescriptionError(ValueError):
    """The XML cannot be turned into a C table."""


@dataclass
class Variable:
    name: str
    type: str
    vr: int
    causality: str
    variability: str
    initial: str
    start: float
    nominal: float
    derivative_of: int | None  # 1-based index of the state, for derivatives
    declared_type: str | None = None  # the Enumeration's SimpleType


@dataclass
class Model:
    identifier: str
    guid: str
    model_exchange: bool
    co_simulation: bool
    variables: list[Variable]  # in XML order
    log_categories: list[str]
    directional_derivatives: bool
    fmu_state: bool


def c_name(name: str) -> str:
    """`der(q1)` -> `der_q1`: a C identifier for a variable name."""
    ident = re.sub(r"[^0-9A-Za-z_]+", "_", name).strip("_")
    if not ident or ident[0].isdigit():
        ident = "v_" + ident
    return ident


# a hand-kept index comment, which the variable order makes redundant (and lets drift)
INDEX_COMMENT = re.compile(r"<!--\s*index\s+\d+\s*-->")


def parse(xml_path: Path) -> Model:
    """The repository's FMI 2.0 XML of a model, checked (ModelDescriptionError naming what is wrong)."""
    text = Path(xml_path).read_text(encoding="utf-8")
    if INDEX_COMMENT.search(text):
        line = text[:INDEX_COMMENT.search(text).start()].count("\n") + 1
        raise ModelDescriptionError(f"{xml_path}:{line}: no <!-- index N --> comments: a variable's index is its "
                                    "position among the ScalarVariables, and the ModelStructure check names it")
    root = ET.fromstring(text)
    me, cs = root.find("ModelExchange"), root.find("CoSimulation")
    identifiers = {e.get("modelIdentifier") for e in (me, cs) if e is not None}
    if len(identifiers) != 1:
        raise ModelDescriptionError(f"{xml_path}: ModelExchange and CoSimulation must share one modelIdentifier")
    for element in (me, cs):
        if element is not None and element.find("SourceFiles") is not None:
            raise ModelDescriptionError(f"{xml_path}: {element.tag} lists SourceFiles; remove them: the build "
                                        "lists every C file of the model's source folders in the packaged XML "
                                        "(ModelBuild.sources, tools/buildconfig.py)")

    enumerations = {t.get("name") for t in root.iter("SimpleType") if t.find("Enumeration") is not None}
    variables = []
    for sv in root.find("ModelVariables").findall("ScalarVariable"):
        type_element = next((child for child in sv if child.tag in STORAGE), None)
        if type_element is None:
            raise ModelDescriptionError(f"{sv.get('name')}: only Real, Integer, Enumeration and Boolean are supported")
        causality = sv.get("causality", "local")
        variability = sv.get("variability", "continuous" if type_element.tag == "Real" else "discrete")
        initial = sv.get("initial") or DEFAULT_INITIAL.get((causality, variability))
        if initial is None:
            initial = "none" if causality in ("input", "independent") else "calculated"
        start = type_element.get("start", "0")
        start_value = {"true": 1.0, "false": 0.0}.get(start, None)
        derivative = type_element.get("derivative")
        declared_type = type_element.get("declaredType") if type_element.tag == "Enumeration" else None
        if type_element.tag == "Enumeration" and declared_type not in enumerations:
            raise ModelDescriptionError(f"{sv.get('name')}: declaredType {declared_type!r} is not an Enumeration "
                                        "of the TypeDefinitions")
        variables.append(Variable(
            name=sv.get("name"),
            type=STORAGE[type_element.tag],
            vr=int(sv.get("valueReference")),
            causality=causality,
            variability=variability,
            initial=initial,
            start=start_value if start_value is not None else float(start),
            nominal=float(type_element.get("nominal", "1")),
            derivative_of=int(derivative) if derivative else None,
            declared_type=declared_type,
        ))

    for t in TYPES:
        vrs = sorted(v.vr for v in variables if v.type == t)
        if vrs != list(range(len(vrs))):
            raise ModelDescriptionError(f"{xml_path}: {t} value references must be 0..{len(vrs) - 1}, got {vrs}")

    problems = model_structure.problems(root.find("ModelStructure"), variables)
    if problems:
        raise ModelDescriptionError(f"{xml_path}: ModelStructure: " + "; ".join(problems))

    categories = [c.get("name") for c in root.iter("Category")]
    if len(categories) > 32:
        raise ModelDescriptionError("at most 32 log categories are supported")
    return Model(
        identifier=identifiers.pop(),
        guid=root.get("guid"),
        model_exchange=me is not None,
        co_simulation=cs is not None,
        variables=variables,
        log_categories=categories,
        directional_derivatives=_capability(xml_path, (me, cs), "providesDirectionalDerivative"),
        fmu_state=_capability(xml_path, (me, cs), "canGetAndSetFMUstate"),
    )


def _capability(xml_path: Path, elements, flag: str) -> bool:
    """A capability flag, which the C layer supports for both interfaces or for neither."""
    values = {e.get(flag, "false") == "true" for e in elements if e is not None}
    if len(values) != 1:
        raise ModelDescriptionError(f"{xml_path}: {flag} must be the same for ModelExchange and CoSimulation")
    return values.pop()


def _c_double(x: float) -> str:
    return repr(float(x))


def render_header(model: Model) -> str:
    lines = [
        f"/* Generated from the modelDescription.xml of {model.identifier} by tools/codegen.py. Do not edit. */",
        "#ifndef MODEL_VARIABLES_H",
        "#define MODEL_VARIABLES_H",
        "",
    ]
    for v in model.variables:
        lines.append(f"#define VR_{c_name(v.name)} {v.vr}u  /* {v.type} {v.name} */")
    lines.append(f"#define MODEL_N_REAL {sum(v.type == 'Real' for v in model.variables)}u  /* Real vr are 0 .. MODEL_N_REAL - 1 */")
    lines += ["", "#endif", ""]
    return "\n".join(lines)


def render_source(model: Model) -> str:
    by_type = sorted(model.variables, key=lambda v: (TYPES.index(v.type), v.vr))
    states = [v for v in model.variables if v.derivative_of is not None]
    rows = []
    for v in by_type:
        causality = "FMU_" + re.sub(r"(?<!^)([A-Z])", r"_\1", v.causality).upper()
        initial = "FMU_INITIAL_NONE" if v.initial == "none" else "FMU_" + v.initial.upper()
        enumeration = "true" if v.declared_type else "false"
        rows.append(f'    {{"{v.name}", FMU_{v.type.upper()}, {v.vr}u, {causality}, '
                    f"FMU_{v.variability.upper()}, {initial}, {_c_double(v.start)}, {enumeration}}},")
    state_vrs = [model.variables[d.derivative_of - 1].vr for d in states]
    nominals = [model.variables[d.derivative_of - 1].nominal for d in states]
    tolerance = next((v.vr for v in model.variables if v.name == "rtol" and v.type == "Real"), -1)
    integrator = next((v.vr for v in model.variables if v.name == "integrator" and v.declared_type), -1)
    start_vrs = state_start_vrs(model, states)
    count = {t: sum(v.type == t for v in model.variables) for t in TYPES}

    def array(ctype, name, values):
        body = ", ".join(values) if values else "0"
        return f"static const {ctype} {name}[] = {{{body}}};"

    return "\n".join([
        f"/* Generated from the modelDescription.xml of {model.identifier} by tools/codegen.py. Do not edit. */",
        '#include "fmu_model.h"',
        "",
        "/* sorted by type, then value reference: Real vr k is entry k */",
        "static const FmuVariable variables[] = {",
        *rows,
        "};",
        "",
        array("unsigned", "state_vr", [f"{vr}u" for vr in state_vrs]),
        array("unsigned", "derivative_vr", [f"{d.vr}u" for d in states]),
        array("double", "state_nominal", [_c_double(x) for x in nominals]),
        *([array("unsigned", "state_start_vr", [f"{vr}u" for vr in start_vrs])] if start_vrs else []),
        "static const char *const log_categories[] = {"
        + ", ".join(f'"{c}"' for c in model.log_categories) + "};",
        "",
        "const FmuModelInfo fmu_model_info = {",
        f'    "{model.identifier}",',
        f'    "{model.guid}",',
        f"    variables, {len(by_type)},",
        f"    {count['Real']}, {count['Integer']}, {count['Boolean']},",
        f"    state_vr, derivative_vr, state_nominal, {len(states)},",
        f"    log_categories, {len(model.log_categories)},",
        f"    {'true' if model.model_exchange else 'false'}, {'true' if model.co_simulation else 'false'},",
        f"    {tolerance}, {integrator},",
        f"    {'true' if model.directional_derivatives else 'false'}, {'true' if model.fmu_state else 'false'},",
        f"    {'state_start_vr' if start_vrs else 'NULL'},",
        "};",
        "",
    ])


def state_start_vrs(model: Model, derivatives: list[Variable]) -> list[int]:
    """The Real vr of the start parameter `<state>_start` of every continuous state (in
    state order), or [] when the model has none; some but not all is an error, and so
    is a start parameter that is not a fixed Real parameter."""
    by_name = {v.name: v for v in model.variables}
    states = [model.variables[d.derivative_of - 1] for d in derivatives]
    found = [by_name.get(f"{s.name}_start") for s in states]
    if not any(found):
        return []
    missing = [f"{s.name}_start" for s, p in zip(states, found) if p is None]
    if missing:
        raise ModelDescriptionError(f"start parameters: {', '.join(missing)} missing (every state needs one, "
                                    "or none does)")
    for s, p in zip(states, found):
        if (p.type, p.causality, p.variability) != ("Real", "parameter", "fixed"):
            raise ModelDescriptionError(f"{p.name}: a start parameter must be a fixed Real parameter")
        if p.start != s.start:
            raise ModelDescriptionError(f"{p.name}: start {p.start!r} differs from the start {s.start!r} of {s.name}")
    return [p.vr for p in found]


def generate(xml_path: Path, out_dir: Path) -> Model:
    """Write model_variables.h/.c for xml_path into out_dir; return the parsed model."""
    model = parse(xml_path)
    out_dir.mkdir(parents=True, exist_ok=True)
    for name, text in (("model_variables.h", render_header(model)), ("model_variables.c", render_source(model))):
        path = out_dir / name
        if not path.exists() or path.read_text() != text:
            path.write_text(text)
    return model
