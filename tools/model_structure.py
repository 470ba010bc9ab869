"""The check of an FMI 2.0 ModelStructure against the variables it indexes.

The ModelStructure names variables by their index, the 1-based position of a ScalarVariable
in ModelVariables. Which variables each list must hold follows from the variables (FMI 2.0,
section 2.2.8), so the lists are checked, and a wrong one is named with the right indices:

- ``Outputs``: every variable with causality output, in index order;
- ``Derivatives``: every variable with a ``derivative`` attribute, in index order (the order of
  the continuous states, as tools/codegen.py numbers them);
- ``InitialUnknowns``: in index order, the outputs with initial approx or calculated, the
  calculated parameters, and the states and derivatives with initial approx or calculated;
- ``dependencies``: indices of variables a value can depend on: the continuous states and
  the inputs, and for an initial unknown also the parameters and the independent variable.

What the dependencies of a variable are is the model's knowledge, not the table's: that part
is only checked to point at possible dependencies.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

LISTS = ("Outputs", "Derivatives", "InitialUnknowns")


def _named(indices: list[int], variables) -> str:
    return ", ".join(f"{i} ({variables[i - 1].name})" if 0 < i <= len(variables) else f"{i} (no such variable)"
                     for i in indices) or "none"


def expected(variables) -> dict[str, list[int]]:
    """The indices each list must hold, from the variables in XML order (codegen.Variable: name,
    causality, initial, derivative_of, the state's 1-based index)."""
    states = {v.derivative_of for v in variables if v.derivative_of is not None}
    derivatives = [k for k, v in enumerate(variables, 1) if v.derivative_of is not None]
    unknown_initially = {"approx", "calculated"}
    initial = [k for k, v in enumerate(variables, 1)
               if (v.causality == "output" and v.initial in unknown_initially)
               or v.causality == "calculatedParameter"
               or ((k in states or k in derivatives) and v.initial in unknown_initially)]
    return {
        "Outputs": [k for k, v in enumerate(variables, 1) if v.causality == "output"],
        "Derivatives": derivatives,
        "InitialUnknowns": initial,
    }


def _possible_dependencies(variables, tag: str) -> set[int]:
    states = {v.derivative_of for v in variables if v.derivative_of is not None}
    knowns = {"input"} if tag != "InitialUnknowns" else {"input", "parameter", "independent"}
    return states | {k for k, v in enumerate(variables, 1) if v.causality in knowns}


def problems(structure: ET.Element | None, variables) -> list[str]:
    """What is wrong with the ModelStructure element (None: absent) for these variables, each
    problem a sentence with the right indices; [] when it is right."""
    if structure is None:
        return ["the ModelStructure element is missing"]
    found = []
    for tag, want in expected(variables).items():
        element = structure.find(tag)
        unknowns = [] if element is None else element.findall("Unknown")
        try:
            listed = [int(u.get("index")) for u in unknowns]
            dependencies = [[int(i) for i in (u.get("dependencies") or "").split()] for u in unknowns]
        except (TypeError, ValueError):
            found.append(f"{tag}: every Unknown needs an integer index, and dependencies of integers")
            continue
        if listed != want:
            extra = [i for i in listed if i not in want]
            missing = [i for i in want if i not in listed]
            why = [f"{_named(extra, variables)} does not belong" if extra else "",
                   f"{_named(missing, variables)} missing" if missing else "",
                   "" if extra or missing else "out of index order, or twice"]
            found.append(f"{tag} lists the indices {' '.join(map(str, listed)) or '(none)'}, the variables make "
                         f"it {' '.join(map(str, want)) or '(none)'} ({'; '.join(w for w in why if w)})")
        allowed = _possible_dependencies(variables, tag)
        for index, depends in zip(listed, dependencies):
            wrong = [i for i in depends if i not in allowed]
            if wrong:
                found.append(f"{tag}: the dependencies of index {index} name {_named(wrong, variables)}: not a "
                             f"state or input{' or parameter' if tag == 'InitialUnknowns' else ''} "
                             f"(those are {' '.join(map(str, sorted(allowed)))})")
    return found
