"""A third plant from nothing but a joint list and a variable table on the chain-plant module
(fmu_src/chain_plant/, docs/new_plant.md): a single pendulum on a fixed base, a uniform rod with
a point mass at its end, hinged about z0 with q1 = 0 upright (x0 up, gravity along -x0). The
test writes its three files into its own folder (the XML, pendulum_chain.c, pendulum_model.c),
builds the FMU with the build's own steps and the framework's sources, and holds its
derivatives, energy, tip, Jacobian and refusals against the pendulum's closed form:

    J = (m + m_rod/3) l^2, s = (m + m_rod/2) l       (inertia and first moment about the hinge)
    J qdd = tau1 - d qd1 + s g sin q1,  E = J qd1^2 / 2 + s g cos q1,  tip = l (sin q1, cos q1)
"""

from __future__ import annotations

import ctypes
import math
import re
import shutil

import numpy as np
import pytest

from conftest import ROOT, LogCapture, build_module, instantiate

SRC = ROOT / "fmu_src"

JOINT_LIST = """#include "chain_plant.h"
#include "serial_chain_recursion.h"

#define PENDULUM_PARAMETERS(X) X(m) X(m_rod) X(l) X(g) X(d)
enum { PENDULUM_PARAMETERS(CHAIN_SLOT) N_PARAMETERS };
static const ChainJoint joints[] = {CHAIN_POLE(CHAIN_P_m, CHAIN_P_m_rod, CHAIN_P_l, CHAIN_P_d)};
#define PENDULUM_SHAPE(ROD) CHAIN_POLE_SHAPE(ROD)
CHAIN_COMPILE_SHAPES(pendulum, pendulum_rod, 1, PENDULUM_SHAPE);
const ChainJointList pendulum_joints = {1, joints, N_PARAMETERS, CHAIN_P_g, 0, chain_compiled_shapes, 2};
"""

VARIABLE_TABLE = """#include "chain_plant.h"
#include "model_variables.h"

#define PENDULUM_PARAMETERS(X) X(m) X(m_rod) X(l) X(g) X(d)
extern const ChainJointList pendulum_joints;
static const FmuParameterRule rules[] = {
    FMU_RULE(m, FMU_NON_NEGATIVE, "the end mass"), FMU_RULE(m_rod, FMU_NON_NEGATIVE, "the rod mass"),
    FMU_RULE(l, FMU_POSITIVE, "the length"), FMU_RULE(g, FMU_FINITE, "gravity"),
    FMU_RULE(d, FMU_NON_NEGATIVE, "the hinge friction")};
static const FmuBodyRule bodies[] = {FMU_BODY("the pendulum", m, m_rod)};
static const unsigned parameter_vr[] = {PENDULUM_PARAMETERS(CHAIN_VR)};
static const ChainTip tips[] = {{0, VR_l, VR_tip_x, VR_tip_y}};
/* x0 up, the tip swings toward y0 */
static const ChainPlant chain_plant = CHAIN_PLANT_TABLE(pendulum_joints, 1, 0, 1);
#include "chain_plant_model.h"
"""

# name, causality, variability, initial, start, extra attributes of <Real>
VARIABLES = [
    ("m", "parameter", "fixed", None, "0.5", ""), ("m_rod", "parameter", "fixed", None, "0.2", ""),
    ("l", "parameter", "fixed", None, "0.5", ""), ("g", "parameter", "fixed", None, "9.81", ""),
    ("d", "parameter", "fixed", None, "0.01", ""),
    ("q1", "output", "continuous", "exact", "0.1", ""), ("qd1", "output", "continuous", "exact", "0", ""),
    ("der(q1)", "local", "continuous", None, None, ' derivative="6"'),
    ("der(qd1)", "local", "continuous", None, None, ' derivative="7"'),
    ("tau1", "input", "continuous", None, "0", ""),
    ("E", "output", "continuous", "calculated", None, ""), ("tip_x", "output", "continuous", "calculated", None, ""),
    ("tip_y", "output", "continuous", "calculated", None, ""),
]
VR = {name: k for k, (name, *_) in enumerate(VARIABLES)}


def model_description() -> str:
    variables = ""
    for vr, (name, causality, variability, initial, start, extra) in enumerate(VARIABLES):
        init = f' initial="{initial}"' if initial else ""
        st = f' start="{start}"' if start is not None else ""
        variables += (f'    <ScalarVariable name="{name}" valueReference="{vr}" causality="{causality}" '
                      f'variability="{variability}"{init}>\n      <Real{extra}{st}/>\n    </ScalarVariable>\n')
    index = {name: vr + 1 for name, vr in VR.items()}
    outputs = "".join(f'      <Unknown index="{index[n]}"/>\n' for n in ("q1", "qd1", "E", "tip_x", "tip_y"))
    derivatives = "".join(f'      <Unknown index="{index[n]}"/>\n' for n in ("der(q1)", "der(qd1)"))
    initial = "".join(f'      <Unknown index="{index[n]}"/>\n' for n in ("der(q1)", "der(qd1)", "E", "tip_x", "tip_y"))
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Pendulum" guid="{{5b0c2f4e-3c0e-4f59-9a51-2d4f0c1b7a11}}"
  variableNamingConvention="structured" numberOfEventIndicators="0">
  <ModelExchange modelIdentifier="Pendulum" completedIntegratorStepNotNeeded="true"
    providesDirectionalDerivative="true"/>
  <LogCategories>
    <Category name="logStatusError"/>
  </LogCategories>
  <ModelVariables>
{variables}  </ModelVariables>
  <ModelStructure>
    <Outputs>
{outputs}    </Outputs>
    <Derivatives>
{derivatives}    </Derivatives>
    <InitialUnknowns>
{initial}    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


@pytest.fixture(scope="module")
def pendulum(tmp_path_factory):
    """The pendulum's unzipped FMU (its XML and linux64 binary), built in the test's own folder."""
    import fmu_build
    from buildconfig import ModelBuild

    folder = tmp_path_factory.mktemp("pendulum")
    build = build_module()
    cartpole = build.configure().model("CartPole")
    (folder / "pendulum_chain.c").write_text(JOINT_LIST)
    (folder / "pendulum_model.c").write_text(VARIABLE_TABLE)
    xml = folder / "modelDescription.xml"
    xml.write_text(model_description())
    # the framework's, the mechanics' and the chain plant's folders, then the pendulum's own: the build
    # compiles every C file of them (ModelBuild.sources)
    model = ModelBuild(identifier="Pendulum", xml=xml, doc_template=cartpole.doc_template, needs_cvode=False,
                       source_dirs=[SRC / "framework", SRC / "fmi2", SRC / "mechanics", SRC / "chain_plant", folder])
    config = build.configure().variant(models=(model,), build_dir=folder / "build", dist=folder / "dist")
    _, binary, _, _ = fmu_build.compile_model(config, model)
    unzipped = folder / "fmu"
    (unzipped / "binaries" / "linux64").mkdir(parents=True)
    shutil.copy(binary, unzipped / "binaries" / "linux64")
    shutil.copy(xml, unzipped / "modelDescription.xml")
    return unzipped


def closed_form(p, q, qd, tau):
    J = (p["m"] + p["m_rod"] / 3.0) * p["l"] ** 2
    s = (p["m"] + p["m_rod"] / 2.0) * p["l"]
    qdd = (tau - p["d"] * qd + s * p["g"] * math.sin(q)) / J
    E = 0.5 * J * qd ** 2 + s * p["g"] * math.cos(q)
    jacobian = {"q1": s * p["g"] * math.cos(q) / J, "qd1": -p["d"] / J, "tau1": 1.0 / J}
    return qdd, E, (p["l"] * math.sin(q), p["l"] * math.cos(q)), jacobian


def started(unzipped, parameters: dict, log=None):
    from fmpy import read_model_description
    md = read_model_description(str(unzipped))
    fmu, log = instantiate("ME", md, str(unzipped), logger=log or LogCapture())
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([VR[k] for k in parameters], list(parameters.values()))
    return fmu, log


CASES = [dict(m=0.5, m_rod=0.2, l=0.5, g=9.81, d=0.01), dict(m=0.0, m_rod=1.3, l=2.0, g=3.7, d=0.5),
         dict(m=2.0, m_rod=0.0, l=0.3, g=-9.81, d=0.0)]


@pytest.mark.parametrize("p", CASES, ids=["rod_and_mass", "rod_only", "point_mass"])
def test_pendulum_against_its_closed_form(pendulum, p):
    fmu, log = started(pendulum, p)
    fmu.exitInitializationMode()
    fmu.enterContinuousTimeMode()
    rng = np.random.default_rng(21)
    for q, qd, tau in rng.uniform([-math.pi, -5.0, -2.0], [math.pi, 5.0, 2.0], (20, 3)):
        fmu.setContinuousStates((ctypes.c_double * 2)(q, qd), 2)
        fmu.setReal([VR["tau1"]], [tau])
        qdd, E, tip, jacobian = closed_form(p, q, qd, tau)
        der = fmu.getReal([VR["der(q1)"], VR["der(qd1)"]])
        assert der[0] == qd and der[1] == pytest.approx(qdd, rel=1e-12, abs=1e-12)
        assert fmu.getReal([VR["E"]])[0] == pytest.approx(E, rel=1e-12, abs=1e-12)
        assert fmu.getReal([VR["tip_x"], VR["tip_y"]]) == pytest.approx(tip, rel=1e-13, abs=1e-15)
        for known, expected in jacobian.items():
            (dqdd,) = fmu.getDirectionalDerivative([VR["der(qd1)"]], [VR[known]], [1.0])
            assert dqdd == pytest.approx(expected, rel=1e-12, abs=1e-12), known
        dtip = fmu.getDirectionalDerivative([VR["tip_x"], VR["tip_y"], VR["E"]], [VR["q1"]], [1.0])
        s_g = (p["m"] + p["m_rod"] / 2.0) * p["l"] * p["g"]
        assert dtip[:2] == pytest.approx([tip[1], -tip[0]], rel=1e-12, abs=1e-14)
        assert dtip[2] == pytest.approx(-s_g * math.sin(q), rel=1e-12, abs=1e-12)
    assert "rror" not in log.text(), log.text()
    fmu.terminate()
    fmu.freeInstance()


def refusal(pendulum, parameters: dict) -> str:
    from fmpy.fmi1 import FMICallException
    fmu, log = started(pendulum, parameters)
    with pytest.raises(FMICallException):
        fmu.exitInitializationMode()
    return log.text()


def test_pendulum_refuses_a_body_without_mass(pendulum):
    text = refusal(pendulum, dict(m=0.0, m_rod=0.0))
    assert re.search(r"parameters m = 0 and m_rod = 0 are invalid: the pendulum has no mass", text), text


def test_pendulum_refuses_a_rule(pendulum):
    text = refusal(pendulum, dict(l=-1.0, d=math.nan))
    assert "parameter l = -1 is invalid: the length must be finite and > 0" in text, text
    assert re.search(r"parameter d = -?nan is invalid", text), text


@pytest.mark.parametrize("values", [dict(m_rod=1e300, l=1e10), dict(m=1e-300, m_rod=0.0, l=1e-20)],
                         ids=["inertia_overflows", "inertia_underflows"])
def test_pendulum_refuses_an_out_of_range_chain(pendulum, values):
    """The chain plant's one check of the chain (chain_plant.c), on a plant it was not written for."""
    text = refusal(pendulum, values)
    assert "out of range" in text and all(f"{k} = {v:g}" in text for k, v in values.items()), text
