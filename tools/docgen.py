"""The documentation/ folder of an FMU: index.html from a hand-written body (the model's
documentation.html) in the page every FMU shares, its variable table generated from the model
description, and licence notices."""

from __future__ import annotations

import html
from pathlib import Path

import codegen

SUNDIALS_NOTICES = [Path("/usr/share/doc/libsundials-dev/copyright"), Path("/usr/include/sundials/NOTICE")]


def variable_table(model: codegen.Model, xml_path: Path | None = None) -> str:
    import xml.etree.ElementTree as ET

    rows = ["<table>", "<tr><th>name</th><th>causality</th><th>variability</th><th>unit</th>"
            "<th>start</th><th>description</th></tr>"]
    units, descriptions = {}, {}
    if xml_path is not None:
        for sv in ET.parse(xml_path).getroot().iter("ScalarVariable"):
            typ = next(iter(sv))
            units[sv.get("name")] = typ.get("unit", "")
            descriptions[sv.get("name")] = sv.get("description", "")
    for v in model.variables:
        start = "" if v.initial in ("calculated", "none") and v.causality != "input" else f"{v.start:g}"
        cells = [v.name, v.causality, v.variability, units.get(v.name, ""), start, descriptions.get(v.name, "")]
        rows.append("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in cells) + "</tr>")
    rows.append("</table>")
    return "\n".join(rows)


PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
body {{ font-family: sans-serif; max-width: 60em; margin: 2em auto; line-height: 1.4; }}
table {{ border-collapse: collapse; }} td, th {{ border: 1px solid #aaa; padding: 0.2em 0.5em; text-align: left; }}
td:nth-child(-n+5) {{ white-space: nowrap; }}
code, pre {{ background: #f4f4f4; }}
</style>
</head>
<body>
{body}</body>
</html>
"""


# {{CVODE_LICENCE}} of a template: the notice of the plants, whose binaries link CVODE
CVODE_LICENCE = """<h2>Licences</h2>
<p>CVODE is part of SUNDIALS, Copyright (c) 2002-2022, Lawrence Livermore National Security and Southern
Methodist University, distributed under the BSD 3-Clause licence: see <code>licenses/</code>.</p>"""


def render(template: Path, model: codegen.Model, xml_path: Path | None = None) -> str:
    body = template.read_text()
    if body.startswith("<!--"):   # the note to the reader of the template, not of the page
        body = body[body.index("-->") + 4:]
    body = body.replace("{{VARIABLES}}", variable_table(model, xml_path)).replace("{{GUID}}", html.escape(model.guid))
    body = body.replace("{{CVODE_LICENCE}}", CVODE_LICENCE)
    return PAGE.format(title=html.escape(f"{model.identifier} FMU"), body=body)


def sundials_license() -> list[tuple[str, bytes]]:
    """The SUNDIALS licence and notice as installed with the library that is linked in."""
    files = [p for p in SUNDIALS_NOTICES if p.exists()]
    if not files:
        raise FileNotFoundError("SUNDIALS licence files not found (libsundials-dev installs them)")
    return [(f"SUNDIALS-{p.name}.txt", p.read_bytes()) for p in files]
