"""The parameter rules in C (FMU_RULE of fmu_parameters.h, in each model's *_model.c and the plant
rules of fmu_src/plant_rules/ it includes) against the min/max of the model's XML, all four models:
each rule's range is what its Real states (min="0" for a value that must be > 0 or >= 0, min="0"
max="1" for a tolerance in (0, 1), neither for a value that need only be finite), and no XML
range is without a rule that enforces it. The FMU refuses what the XML excludes (and, where FMI
cannot say it, a little more: > 0 is stated as min="0")."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from conftest import build_module

ROOT = Path(__file__).resolve().parents[1]
RULES_DIR = ROOT / "fmu_src" / "plant_rules"
BOUNDS = {"FMU_POSITIVE": {"min": "0"}, "FMU_NON_NEGATIVE": {"min": "0"},
          "FMU_OPEN_UNIT": {"min": "0", "max": "1"}, "FMU_FINITE": {}}
MODELS = build_module().MODELS


def c_rules(model) -> dict[str, str]:
    """name -> FMU_ range of every FMU_RULE the model's own C file states or includes."""
    (source,) = model.folder.glob("*_model.c")
    text = source.read_text()
    for header in re.findall(r'#include "(\w+_rules\.h)"', text):
        text += (RULES_DIR / header).read_text()
    rules = re.findall(r"FMU_RULE\((\w+), (FMU_\w+),", text)
    assert len(rules) == len({name for name, _ in rules}), f"{source.name}: a parameter with two rules"
    return dict(rules)


def xml_bounds(model) -> dict[str, dict[str, str]]:
    """name -> its min/max, of every Real variable of the XML."""
    out = {}
    for sv in ET.parse(model.xml).getroot().iter("ScalarVariable"):
        real = sv.find("Real")
        if real is not None:
            out[sv.get("name")] = {k: real.get(k) for k in ("min", "max") if real.get(k) is not None}
    return out


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.identifier)
def test_each_rule_is_the_xml_range(model):
    rules, bounds = c_rules(model), xml_bounds(model)
    assert len(rules) >= 8, rules   # the parse found the rules
    for name, range_ in rules.items():
        assert name in bounds, f"{model.identifier}: rule for {name}, which the XML does not have"
        assert bounds[name] == BOUNDS[range_], f"{model.identifier}: {name} is {range_}, the XML says {bounds[name]}"


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.identifier)
def test_no_xml_range_without_a_rule(model):
    rules = c_rules(model)
    unenforced = [name for name, b in xml_bounds(model).items() if b and name not in rules]
    assert unenforced == [], f"{model.identifier}: XML ranges no C rule enforces: {unenforced}"


def test_a_plant_and_its_controller_share_the_plant_rules():
    """The controllers believe in their plants: the same rules, from the same header."""
    by_id = {m.identifier: c_rules(m) for m in MODELS}
    for plant, controller in [("CartPole", "CartPoleController"), ("CartDoublePole", "CartDoublePoleController")]:
        shared = {k: v for k, v in by_id[plant].items() if k != "rtol"}
        assert shared.items() <= by_id[controller].items(), (plant, controller)
