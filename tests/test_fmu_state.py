"""FMU state: fmi2GetFMUstate ... fmi2DeSerializeFMUstate of CartPole (ME and CS) and of
CartPoleController (CS, whose hysteresis mode is model state, not a variable).

What is checked, and why the comparisons are exact:

- A restored instance continues *bit-identically* (float.hex / tobytes equality, no
  tolerance): restoring is a copy of numbers, and a Co-Simulation step is a deterministic
  function of (time, states, inputs, parameters, tolerance, model state). Any difference,
  even of one ulp, means something the step depends on was not saved or not restored.
- The same holds across processes: the serialized bytes are written to a file and a
  fresh Python process (new FMU instance, new CVODE) continues from them.
- The byte string is parsed here with `struct`, from the format documented in
  fmu_src/framework/fmu_state.h (never from the C code), and a Python re-encoder of that
  format must reproduce the FMU's bytes exactly. The crafted corruptions below are built
  with that re-encoder and a fresh CRC-32 (zlib.crc32 is the same IEEE 802.3 CRC), so that
  each one reaches the check it is meant to reach instead of failing the checksum.
- Every invalid byte string is refused with fmi2Error and a logged message, and leaves
  both the instance and an existing FMUstate untouched. A separate process repeats the
  refusals with each byte string placed right before an inaccessible (PROT_NONE) page and
  right after one, so that a read past either end of the buffer is a segmentation fault
  (a non-zero exit of that process), not a silent read of neighbouring heap memory.
"""

from __future__ import annotations

import json
import math
import struct
import zlib
from ctypes import byref, c_size_t, create_string_buffer
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi2 import fmi2LastSuccessfulTime

from conftest import CONTROLLER_FMU, LogCapture, instantiate
from fmu_state_support import (_ptr, bool_vrs, controller_at, controller_inputs, controller_outputs, CONTROLLER_PARAMS,
                               crafted, cs_run, deserialize, errors, expected_size, FMI2_ERROR, FMI2_OK, H,
                               init_cartpole, init_controller, int_vrs, PARAMS, parse_state, real_vrs, restore,
                               run_child, same_bits, serialize, snapshot, STATE_NAMES, status_of, Target, X0)
from fmu_state_support import make_controller, target  # noqa: F401 (fixtures)

# ---------------------------------------------------------------------------
# save, run, restore, run again
# ---------------------------------------------------------------------------


def test_restore_repeats_the_run_bit_identically(target):
    fmu = target.fmu
    before = target.values()
    state = fmu.getFMUstate()
    inputs = target.inputs(40, seed=12)
    first, t_end = target.run(fmu, target.t, inputs)
    assert not same_bits(target.values()[0], before[0])  # the run really changed the instance
    fmu.setFMUstate(state)
    assert same_bits(target.values()[0], before[0]) and target.values()[1] == before[1]
    second, t_end2 = target.run(fmu, target.t, inputs)
    assert same_bits(first, second)
    assert t_end2 == t_end
    if target.label == "controller":
        assert set(first[:, -1]) == {0.0, 1.0}  # the run went through both modes
    # the same state can be set again, after yet another (different) run
    target.run(fmu, t_end, target.inputs(5, seed=13))
    fmu.setFMUstate(state)
    third, _ = target.run(fmu, target.t, inputs)
    assert same_bits(first, third)
    assert not errors(target.log), target.log.text()
    if target.kind == "CS":
        # CS: the time is restored too (doStep refuses a currentCommunicationPoint that is not the FMU's)
        assert fmu.getRealStatus(fmi2LastSuccessfulTime) == t_end
        fmu.setFMUstate(state)
        assert fmu.getRealStatus(fmi2LastSuccessfulTime) == target.t
        assert status_of(fmu.fmi2DoStep, fmu.component, t_end, H, 1) == FMI2_ERROR
    fmu.freeFMUstate(state)


def test_restore_into_reset_instance_brings_back_parameters(target, vr, cvr):
    """After fmi2Reset the instance holds the start values; the restored state brings back the
    non-default parameters, states, inputs and time, and the life-cycle state."""
    fmu = target.fmu
    before = target.values()
    state = fmu.getFMUstate()
    inputs = target.inputs(20, seed=14)
    first, _ = target.run(fmu, target.t, inputs)
    fmu.reset()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()  # defaults: another plant (CartPole) and a fresh mode (controller)
    assert not same_bits(target.values()[0], before[0])
    fmu.setFMUstate(state)
    assert same_bits(target.values()[0], before[0])
    if target.label != "controller":
        assert fmu.getReal([vr[k] for k in PARAMS]) == list(PARAMS.values())
    else:
        assert fmu.getReal([cvr[k] for k in CONTROLLER_PARAMS]) == list(CONTROLLER_PARAMS.values())
    second, _ = target.run(fmu, target.t, inputs)
    assert same_bits(first, second)
    fmu.freeFMUstate(state)


def test_me_restore_brings_back_the_life_cycle_state(make_instance, vr):
    """Saved in continuous-time mode, restored in event mode: continuous-time calls work again
    (fmi2SetContinuousStates is allowed in continuous-time mode only)."""
    fmu, log = make_instance("ME", name="me-mode")
    init_cartpole(fmu, vr, "ME")
    state = fmu.getFMUstate()
    fmu.enterEventMode()
    x = np.array(X0)
    assert status_of(fmu.fmi2SetContinuousStates, fmu.component, _ptr(x), 4) == FMI2_ERROR
    assert "illegal call sequence" in log.text()
    fmu.setFMUstate(state)
    assert status_of(fmu.fmi2SetContinuousStates, fmu.component, _ptr(x), 4) == FMI2_OK
    fmu.freeFMUstate(state)


def test_deserialized_state_continues_in_another_instance(target):
    """Serialized, deserialized into a second, fresh instance of the same process: same run."""
    data = snapshot(target.fmu)
    # one logger for both: FMPy's logger proxy is process-global, so messages of every
    # instance go to the logger of the instance created last
    other, log = instantiate(target.kind, target.md, target.unzipdir, "other", target.log)
    try:
        restore(other, data)
        assert same_bits(target.values(other)[0], target.values()[0])
        inputs = target.inputs(30, seed=15)
        a, _ = target.run(target.fmu, target.t, inputs)
        b, _ = target.run(other, target.t, inputs)
        assert same_bits(a, b)
        assert not errors(log), log.text()
    finally:
        other.freeInstance()


# ---------------------------------------------------------------------------
# serialized -> a new process
# ---------------------------------------------------------------------------


def _continue_from_file(config_path: str) -> None:
    """Entry point of the child process: a fresh instance continues from the serialized state."""
    cfg = json.loads(Path(config_path).read_text())
    md = read_model_description(cfg["fmu"])
    target = Target(cfg["label"], cfg["kind"], md, cfg["unzipdir"], None, LogCapture(),
                    float.fromhex(cfg["t"]), cfg["input_vrs"], cfg["real_out"], cfg["int_out"], cfg["m"])
    fmu, log = instantiate(cfg["kind"], md, cfg["unzipdir"], "child-process")
    restore(fmu, Path(cfg["state"]).read_bytes())
    restored = np.array(target.values(fmu)[0])
    rows, t_end = target.run(fmu, target.t, np.load(cfg["inputs"]))
    np.save(cfg["restored"], restored)
    np.save(cfg["rows"], rows)
    Path(cfg["t_end"]).write_text(float(t_end).hex())
    assert not errors(log), log.text()
    fmu.terminate()
    fmu.freeInstance()


def test_serialized_state_continues_identically_in_a_new_process(target, tmp_path, fmu_path):
    data = snapshot(target.fmu)
    inputs = target.inputs(60, seed=16)
    (tmp_path / "state.bin").write_bytes(data)
    np.save(tmp_path / "inputs.npy", inputs)
    config = {
        "label": target.label, "kind": target.kind, "unzipdir": str(target.unzipdir),
        "fmu": str(fmu_path if target.label != "controller" else CONTROLLER_FMU),
        "t": float(target.t).hex(), "input_vrs": target.input_vrs, "real_out": target.real_out,
        "int_out": target.int_out, "m": target.m, "state": str(tmp_path / "state.bin"),
        "inputs": str(tmp_path / "inputs.npy"), "restored": str(tmp_path / "restored.npy"),
        "rows": str(tmp_path / "rows.npy"), "t_end": str(tmp_path / "t_end.txt"),
    }
    here, t_end = target.run(target.fmu, target.t, inputs)
    child = run_child(__name__, "_continue_from_file", config, tmp_path)
    assert child.returncode == 0, child.stdout + child.stderr
    restored = np.load(tmp_path / "restored.npy")
    assert same_bits(restored, parse_state(data).reals)
    there = np.load(tmp_path / "rows.npy")
    assert here.shape == (60, len(target.real_out) + len(target.int_out))
    assert same_bits(here, there), f"max |diff| {np.max(np.abs(here - there))}"
    assert float.fromhex((tmp_path / "t_end.txt").read_text()) == t_end


# ---------------------------------------------------------------------------
# the controller: its hysteresis mode lives in the state
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("saved_mode", [1, 0])
def test_controller_mode_is_saved_and_restored(make_controller, cvr, saved_mode):
    """Two controllers at the same inputs (q2 = 0.5, between catch 0.3 and release 0.8) but
    with different committed modes: the state of one, set into the other, makes the other
    behave exactly as the first (mode, force and the following steps)."""
    log = LogCapture()  # shared: FMPy's logger proxy is process-global (the last registered logger)
    a, _ = make_controller("A", log)
    b, _ = make_controller("B", log)
    init_controller(a, cvr)
    init_controller(b, cvr)
    ta = controller_at(a, cvr, saved_mode)
    tb = controller_at(b, cvr, 1 - saved_mode)
    assert ta != tb  # so that b stepping on from ta (below) shows that the time was restored too
    out_a, out_b = controller_outputs(a, cvr), controller_outputs(b, cvr)
    assert out_a[1] == saved_mode and out_b[1] == 1 - saved_mode
    assert out_a[0][0] != out_b[0][0]  # LQR and energy pump ask for different forces here
    data = snapshot(a)
    assert parse_state(data).model_state == [float(saved_mode)]
    assert parse_state(data).integers == [saved_mode]
    restore(b, data)
    assert controller_outputs(b, cvr) == out_a
    ins = [cvr[k] for k in STATE_NAMES]
    seq = np.array([controller_inputs(q2) for q2 in (0.5, 0.7, 0.6, 0.9, 0.5, 0.2, 0.5)])
    ra, _ = cs_run(a, ta, H, ins, seq, [cvr["tau1"], cvr["energy_error"]], [cvr["mode"]])
    rb, _ = cs_run(b, ta, H, ins, seq, [cvr["tau1"], cvr["energy_error"]], [cvr["mode"]])
    assert same_bits(ra, rb)
    assert not errors(log), log.text()


@pytest.mark.parametrize("bad_mode", [2.0, -1.0, 0.5, 1e300, math.inf, math.nan])
def test_controller_refuses_a_state_with_an_unknown_mode(make_controller, cvr, bad_mode):
    fmu, log = make_controller("mode-check")
    init_controller(fmu, cvr)
    t = controller_at(fmu, cvr, 1)
    valid = snapshot(fmu)
    # positive control of the crafting: the same patch with mode 0 is taken and means swing-up
    other, _ = make_controller("mode-0", log)
    init_controller(other, cvr)
    restore(other, crafted(valid, model_state=[0.0]))
    assert controller_outputs(other, cvr)[1] == 0
    # and restoring the genuine balance state puts it back
    restore(other, valid)
    assert controller_outputs(other, cvr)[1] == 1

    before = controller_outputs(fmu, cvr)
    bad = crafted(valid, model_state=[bad_mode])
    assert zlib.crc32(bad[:-4]) == struct.unpack("<I", bad[-4:])[0]
    log.clear()
    st, state = deserialize(fmu, bad)
    if st == FMI2_OK:  # the model's part may also be checked only when the state is set
        st = status_of(fmu.fmi2SetFMUstate, fmu.component, state)
        fmu.freeFMUstate(state)
    assert st == FMI2_ERROR
    assert any("mode" in m for m in errors(log)), log.text()
    # refused means unchanged: same mode, same outputs, same next step
    assert controller_outputs(fmu, cvr) == before
    fmu.doStep(t, H)
    assert controller_outputs(fmu, cvr)[1] == 1


# ---------------------------------------------------------------------------
# getFMUstate / freeFMUstate / sizes
# ---------------------------------------------------------------------------


def test_get_state_overwrites_an_existing_state(target):
    fmu = target.fmu
    state = fmu.getFMUstate()
    first = serialize(fmu, state)
    values_first = target.values()
    _, t2 = target.run(fmu, target.t, target.inputs(5, seed=17))
    values_second = target.values()
    assert fmu.fmi2GetFMUstate(fmu.component, byref(state)) == FMI2_OK  # into the existing one
    second = serialize(fmu, state)
    assert second != first
    assert parse_state(second).reals == values_second[0]
    fresh = fmu.getFMUstate()
    assert serialize(fmu, fresh) == second
    # setting it goes to the second point, not the first
    target.run(fmu, t2, target.inputs(3, seed=18))
    fmu.setFMUstate(state)
    assert same_bits(target.values()[0], values_second[0])
    assert not same_bits(values_second[0], values_first[0])
    fmu.freeFMUstate(fresh)
    fmu.freeFMUstate(state)


def test_free_state_sets_it_to_null(target):
    fmu = target.fmu
    state = fmu.getFMUstate()
    assert state.value is not None
    assert fmu.fmi2FreeFMUstate(fmu.component, byref(state)) == FMI2_OK
    assert state.value is None
    # freeing a NULL state is a no-op, not an error (FMI 2.0: *FMUstate NULL is allowed)
    assert fmu.fmi2FreeFMUstate(fmu.component, byref(state)) == FMI2_OK
    assert state.value is None
    # a deserialized one, too
    st, state = deserialize(fmu, snapshot(fmu))
    assert st == FMI2_OK and state.value is not None
    fmu.freeFMUstate(state)
    assert state.value is None


def test_serialized_size_matches_the_documented_formula(target):
    fmu = target.fmu
    md = target.md
    state = fmu.getFMUstate()
    size = c_size_t()
    assert fmu.fmi2SerializedFMUstateSize(fmu.component, state, byref(size)) == FMI2_OK
    data = serialize(fmu, state)
    formula = expected_size(md.coSimulation.modelIdentifier, md.guid, len(real_vrs(md)), len(int_vrs(md)),
                            len(bool_vrs(md)), target.m)
    assert size.value == len(data) == formula
    # a larger buffer is fine and only the state's bytes are written
    big = create_string_buffer(b"\xa5" * (size.value + 16), size.value + 16)
    assert fmu.fmi2SerializeFMUstate(fmu.component, state, big, size.value + 16) == FMI2_OK
    assert big.raw[:size.value] == data and big.raw[size.value:] == b"\xa5" * 16
    fmu.freeFMUstate(state)
