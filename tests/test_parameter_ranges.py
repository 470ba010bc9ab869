"""The parameter rules in C (the FmuParameterRule table of each model's *_model.c, with the plant
rules of fmu_src/plant_rules/ and fmu_src/control/ it includes, as the C preprocessor expands them)
against the min/max of the model's XML, all four models:
each rule's range is what its Real states (min="0" for a value that must be > 0 or >= 0, min="0"
max="1" for a tolerance in (0, 1), neither for a value that need only be finite), and no XML
range is without a rule that enforces it. The FMU refuses what the XML excludes (and, where FMI
cannot say it, a little more: > 0 is stated as min="0")."""

from __future__ import annotations

import re
import subprocess
import xml.etree.ElementTree as ET

import pytest

import codegen
from conftest import build_module

BOUNDS = {"FMU_POSITIVE": {"min": "0"}, "FMU_NON_NEGATIVE": {"min": "0"},
          "FMU_OPEN_UNIT": {"min": "0", "max": "1"}, "FMU_FINITE": {}}
MODELS = build_module().MODELS


_rules: dict = {}


def c_rules(model, tmp_path_factory) -> dict[str, str]:
    """name -> FMU_ range of every rule of the model's own C file, macros expanded."""
    if model.identifier not in _rules:
        (source,) = model.folder.glob("*_model.c")
        gen = tmp_path_factory.mktemp(model.identifier)
        codegen.generate(model.xml, gen)
        includes = [f"-I{d}" for d in [gen, *model.source_dirs]]
        expanded = subprocess.run(["cc", "-E", "-P", *includes, str(source)], check=True, capture_output=True,
                                  text=True).stdout
        (table,) = re.findall(r"FmuParameterRule rules\[\] = \{(.*?)\};", expanded, re.S)
        rules = re.findall(r'\{"(\w+)", \d+u, \((FMU_\w+)\), \(', table)
        assert len(rules) == len({name for name, _ in rules}), f"{source.name}: a parameter with two rules"
        _rules[model.identifier] = dict(rules)
    return _rules[model.identifier]


def xml_bounds(model) -> dict[str, dict[str, str]]:
    """name -> its min/max, of every Real variable of the XML."""
    out = {}
    for sv in ET.parse(model.xml).getroot().iter("ScalarVariable"):
        real = sv.find("Real")
        if real is not None:
            out[sv.get("name")] = {k: real.get(k) for k in ("min", "max") if real.get(k) is not None}
    return out


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.identifier)
def test_each_rule_is_the_xml_range(model, tmp_path_factory):
    rules, bounds = c_rules(model, tmp_path_factory), xml_bounds(model)
    assert len(rules) >= 8, rules   # the parse found the rules
    for name, range_ in rules.items():
        assert name in bounds, f"{model.identifier}: rule for {name}, which the XML does not have"
        assert bounds[name] == BOUNDS[range_], f"{model.identifier}: {name} is {range_}, the XML says {bounds[name]}"


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.identifier)
def test_no_xml_range_without_a_rule(model, tmp_path_factory):
    rules = c_rules(model, tmp_path_factory)
    unenforced = [name for name, b in xml_bounds(model).items() if b and name not in rules]
    assert unenforced == [], f"{model.identifier}: XML ranges no C rule enforces: {unenforced}"


def test_a_plant_and_its_controller_share_the_plant_rules(tmp_path_factory):
    """The controllers believe in their plants: the same rules, from the same header."""
    by_id = {m.identifier: c_rules(m, tmp_path_factory) for m in MODELS}
    for plant, controller in [("CartPole", "CartPoleController"), ("CartDoublePole", "CartDoublePoleController")]:
        shared = {k: v for k, v in by_id[plant].items() if k != "rtol"}
        assert shared.items() <= by_id[controller].items(), (plant, controller)
