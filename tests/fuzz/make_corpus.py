"""Write the seed corpora of the fuzz harnesses: one file per scenario, in the byte language
of the harness, so the fuzzer starts from inputs that reach every part of the FMU; and the
hand-written regression inputs (crash inputs the fuzzer writes are copied there as they are):

    tests/fuzz/corpus/, regressions/              fuzz_fmi2.c on CartPole
    tests/fuzz/fmi3/corpus/, fmi3/regressions/    fuzz_fmi3.c on CartPole (FMI 3.0)
    tests/fuzz/controller/corpus/, .../regressions/  fuzz_fmi2.c on CartPoleController
    tests/fuzz/double_controller/corpus/, .../regressions/  fuzz_fmi2.c on CartDoublePoleController

Run it again after changing a harness's encoding:

    python tests/fuzz/make_corpus.py
"""

from __future__ import annotations

import struct
from pathlib import Path

HERE = Path(__file__).resolve().parent

# fuzz_common.h's SPECIAL table, by position
SPECIAL = [0.0, "-0", 1.0, -1.0, 0.5, 0.1, 1e-3, 1e-9, 1e-300, 5e-324, 2.2250738585072014e-308, 1e300,
           1.7976931348623157e308, -1.7976931348623157e308, "inf", "-inf", "nan", "-nan", 3.0,
           3.14159265358979, -3.0, 10.0, 100.0, 1e6, -1e6, 1e154, 2.0, 9.81, 1e-12, 1e-6, 0.01, 1e15]

# value references (modelDescription.xml)
M1, M2, L, G, FP, FA, RTOL, Q1, Q2, QD1, QD2 = range(11)
DER_Q1, DER_Q2, DER_QD1, DER_QD2, TAU1, TAU2, E, TIP_X, TIP_Y = range(11, 20)

# operation codes ((code & 0x7F) % 21), slot 1 with bit 7
INSTANTIATE, FREE, SETUP, ENTER_INIT, EXIT_INIT, TERMINATE, RESET, LOGGING, GET_REAL, SET_REAL = range(10)
OTHER_TYPES, FMU_STATE, DIRECTIONAL, MODEL_EXCHANGE, DO_STEP, CO_SIMULATION, SIMULATE = 11, 12, 14, 15, 16, 17, 18
FAIL_ALLOCATION = 20


def r(x) -> bytes:
    """A double: a SPECIAL index when there is one, else raw bits."""
    for k, s in enumerate(SPECIAL):
        if isinstance(x, str) and x == s:
            return bytes([k])
        if not isinstance(x, str) and not isinstance(s, str) and x == s:
            return bytes([k])
    value = float(x) if not isinstance(x, str) else float(x)
    return bytes([224]) + struct.pack("<d", value)


def count(n: int) -> int:
    """The byte that fuzz_common.h's length() reads as n (up to MAX_ARRAY = 24)."""
    return n if n < 6 else 200 + n


def op(code: int, *parts: bytes | int, slot: int = 0) -> bytes:
    out = bytes([code | (0x80 if slot else 0)])
    for p in parts:
        out += bytes([p]) if isinstance(p, int) else p
    return out


def set_real(pairs, slot=0) -> bytes:
    body = bytes([count(len(pairs)), 0])
    for vr, x in pairs:
        body += bytes([vr]) + r(x)
    return op(SET_REAL, body, slot=slot)


def get_real(vrs, slot=0, flags=0) -> bytes:
    return op(GET_REAL, bytes([count(len(vrs)), flags] + list(vrs)), slot=slot)


def step(h, mode=0, t=None) -> bytes:
    return op(DO_STEP, mode, *( [r(t)] if t is not None else []), r(h))


def simulate(inputs, step_byte=0) -> bytes:
    """Steps with the model's Real inputs set to each tuple of `inputs` first."""
    body = bytes([len(inputs) - 1])
    for values in inputs:
        body += b"".join(r(x) for x in values) + bytes([step_byte])
    return op(SIMULATE, body)


def fmu_state(which, index=0, *extra: int) -> bytes:
    return op(FMU_STATE, which, index, *extra)


# first byte: bit 0 Co-Simulation, bit 1 initialize, bit 2 (ME) enter continuous-time mode
CS_READY, ME_READY, CS_FRESH, ME_FRESH = 0b011, 0b110, 0b001, 0b000

SEEDS = {
    "cs_steps": bytes([CS_READY]) + simulate([(1.0, 0.0), (-1.0, 0.5), (0.5, 0.0), (0.0, 0.0)], 9)
    + get_real([Q1, Q2, QD1, QD2, E, TIP_X, TIP_Y]) + op(TERMINATE) + op(RESET),
    "me_steps": bytes([ME_READY]) + simulate([(1.0, 0.0), (2.0, 0.0), (0.0, 1.0)])
    + op(MODEL_EXCHANGE, 6, r(0), r(0), r(0), r(0)) + get_real([DER_QD1, DER_QD2, E]),
    "cs_setup_parameters": bytes([CS_FRESH]) + set_real([(M1, 2.0), (L, 1.0), (RTOL, 1e-6), (Q2, 3.0)])
    + op(SETUP, 3, r(1e-6), r(0.0), r(10.0)) + op(ENTER_INIT) + op(EXIT_INIT) + step(0.5) + step(0.5, 0)
    + step(100.0),
    "bad_parameters": bytes([ME_FRESH]) + set_real([(M1, 0.0), (L, -1.0), (FA, "nan"), (G, "inf")])
    + op(ENTER_INIT) + op(EXIT_INIT) + get_real([M1, Q1]) + op(RESET) + op(ENTER_INIT) + op(EXIT_INIT),
    "state_round_trip": bytes([CS_READY]) + simulate([(1.0, 0.0), (0.0, 0.0)], 4)
    + fmu_state(0, 0) + fmu_state(3, 0) + simulate([(2.0, 0.0)], 4) + fmu_state(1, 0)
    + fmu_state(5, 1) + fmu_state(2, 0),
    "state_mutated": bytes([CS_READY]) + fmu_state(0, 1) + fmu_state(3, 1)
    # 3 edits, repair length and checksum: a value, the life-cycle state field, a count
    + fmu_state(4, 2, 3, 0b11, 60, 130, *r("nan"), 20, 200, 1, 0, 0, 0, 30, 10, 99)
    + fmu_state(1, 2) + get_real([Q1, Q2, E]) + step(0.01),
    "state_between_instances": bytes([ME_READY]) + op(INSTANTIATE, 0b0000_0000, 0, slot=1)
    + fmu_state(0, 0) + fmu_state(3, 0) + op(FMU_STATE | 0x80, 5, 0) + op(ENTER_INIT, slot=1)
    + op(FMU_STATE | 0x80, 1, 0) + op(GET_REAL | 0x80, bytes([2, 0, Q2, E])),
    "directional": bytes([ME_READY]) + op(DIRECTIONAL, 4, 2, 0, DER_QD1, DER_QD2, E, TIP_X, Q2, r(1.0), TAU1,
                                          r(0.5)) + op(DIRECTIONAL, 1, 1, 0, DER_QD1, M1, r(1.0)),
    "step_sizes": bytes([CS_READY]) + step(0.0) + step(-0.01) + step("nan") + step("inf") + step(1e-300)
    + step(0.01, 1, 1.0) + step(0.01, 2, 5.0) + step(1e6),
    "model_exchange_calls": bytes([ME_READY]) + op(MODEL_EXCHANGE, 4, r(0.5), r(0.5), r(0.5), r(0.5), r(1.0))
    + op(MODEL_EXCHANGE, 5, r(0.1), r(3.0), r(1.0), r(-2.0)) + op(MODEL_EXCHANGE, 0x80 | 6, 3, r(0), r(0), r(0))
    + op(MODEL_EXCHANGE, 0x40 | 3) + op(MODEL_EXCHANGE, 0) + op(MODEL_EXCHANGE, 1, r(0), r(0), r(0), r(0))
    + op(MODEL_EXCHANGE, 2, r(0), r(0), r(0), r(0)) + op(MODEL_EXCHANGE, 0x80 | 7, 1, r(0)),
    "co_simulation_calls": bytes([CS_READY]) + op(CO_SIMULATION, 1, 2, Q1, Q2, 1, r(0))
    + op(CO_SIMULATION, 3, 3, Q1, Q2, 1, r(0)) + op(CO_SIMULATION, 0, 0, Q1, Q2, 1, r(0))
    + op(CO_SIMULATION, 6, 0, TAU1, TAU2, 1, r(1.0)) + op(CO_SIMULATION, 0x40 | 1, 2, 0, 0, 0, r(0)),
    "instantiate_variants": bytes([CS_FRESH]) + op(INSTANTIATE, 0b0100_0001, 3, 1, slot=1)
    + op(INSTANTIATE, 0b0000_1001, 0, slot=1) + op(INSTANTIATE, 0b0001_0000, 0, slot=1)
    + op(GET_REAL, bytes([1, 0, 200]), slot=1) + op(INSTANTIATE, 0b0000_0100, 1, slot=1) + op(FREE, slot=1),
    "logging_and_types": bytes([ME_FRESH]) + op(LOGGING, 2, 0, 3, 1) + op(LOGGING, 1, 4, 1)
    + op(OTHER_TYPES, 0, 1, 0) + op(OTHER_TYPES, 5, 2, 0, 1) + op(OTHER_TYPES, 8 | 2, 1),
    "failing_allocations": bytes([CS_READY]) + op(FAIL_ALLOCATION, 0) + fmu_state(0, 0)
    + op(FAIL_ALLOCATION, 1) + fmu_state(0, 1) + fmu_state(3, 0) + op(FAIL_ALLOCATION, 0) + fmu_state(5, 2)
    + op(INSTANTIATE, 0b0100_0001, 2, 0, slot=1) + op(FAIL_ALLOCATION, 0, slot=1) + op(RESET, slot=1),
    "huge_values": bytes([CS_READY]) + set_real([(TAU1, 1e300), (QD1, 1e154)]) + get_real([E])
    + step(1.0) + get_real([Q1, E]) + op(RESET) + set_real([(QD2, 1e15)]) + op(ENTER_INIT) + op(EXIT_INIT),
}


# a structured edit of a serialized state (fuzz_fmi2.c, op_fmu_state case 4): field 0 is the
# life-cycle state (value: the bit number), 1 the flags, 2..6 the five times, 7 + vr a Real value
def field_edit(field: int, *value: int) -> tuple[int, ...]:
    return (0, 200, field, *value)


TERMINATED_BIT = 7
# inputs that found bugs, written in the harness's language (fixes: see tests/fuzz/README.md)
REGRESSIONS = {
    # a checksum-valid state with q2 = NaN in the terminated state: taken, then fmi2GetReal gave NaN with fmi2OK
    "fmu_state_nan_state_value": bytes([CS_READY]) + fmu_state(0, 0) + fmu_state(3, 0)
    + fmu_state(4, 1, 2, 0b11, *field_edit(0, TERMINATED_BIT), *field_edit(7 + Q2, *r("nan")))
    + fmu_state(1, 1) + get_real([Q2]),
    # a checksum-valid state with a NaN last successful time: fmi2GetRealStatus gave NaN with fmi2OK
    "fmu_state_nan_last_successful_time": bytes([CS_READY]) + fmu_state(0, 0) + fmu_state(3, 0)
    + fmu_state(4, 1, 1, 0b11, *field_edit(6, *r("nan"))) + fmu_state(1, 1)
    + op(CO_SIMULATION, 1, 2, Q1, Q1, 1, r(0)),
}


# ---- CartPoleController through fuzz_fmi2.c (its value references: fmu_src/controller/modelDescription.xml)

C_M1, C_M2, C_L, C_G, C_FP, C_FA, U_MAX, K_ENERGY, A_SWING = range(9)
THETA_CATCH, THETA_RELEASE, R_TAU1 = 13, 14, 19
C_Q1, C_Q2, C_QD1, C_QD2, C_TAU1, C_TAU2, ENERGY_ERROR, K_Q1, K_Q2, K_QD1, K_QD2, C_M_ROD = range(20, 32)
C_OUTPUTS = [C_TAU1, C_TAU2, ENERGY_ERROR, K_Q1, K_Q2, K_QD1, K_QD2]
C_ME = 0b000   # asks for Model Exchange: the controller has none, the harness starts in Co-Simulation

def controller_life_cycle_seeds(q1: int, q2: int, tau1: int, tau2: int) -> dict[str, bytes]:
    """The seeds every controller harness shares (its FMU state, instantiation, failing allocations,
    calls and types), on the controller's value references of q1, q2, tau1 and tau2."""
    return {
        "state_mutated": bytes([CS_READY]) + fmu_state(0, 1) + fmu_state(3, 1)
        + fmu_state(4, 2, 3, 0b11, 60, 130, *r("nan"), 20, 200, 1, 0, 0, 0, 30, 10, 99) + fmu_state(1, 2)
        + get_real([tau1]) + step(0.01),
        "instantiate_variants": bytes([C_ME]) + op(INSTANTIATE, 0b0000_0000, 0, slot=1)
        + op(INSTANTIATE, 0b0100_0001, 3, 1, slot=1) + op(INSTANTIATE, 0b0000_1001, 0, slot=1)
        + op(INSTANTIATE, 0b0000_0001, 0, slot=1) + op(FMU_STATE | 0x80, 0, 0) + op(FMU_STATE, 1, 0)
        + op(FREE, slot=1),
        "failing_allocations": bytes([CS_READY]) + op(FAIL_ALLOCATION, 0) + fmu_state(0, 0) + op(FAIL_ALLOCATION, 1)
        + fmu_state(0, 1) + fmu_state(3, 1) + op(INSTANTIATE, 0b0100_0001, 2, 0, slot=1)
        + op(FAIL_ALLOCATION, 0, slot=1) + op(RESET, slot=1),
        "calls_and_types": bytes([CS_READY]) + op(CO_SIMULATION, 1, 2, q1, tau1, 1, r(0))
        + op(CO_SIMULATION, 6, 0, q1, q2, 1, r(1.0)) + op(CO_SIMULATION, 7, 0, tau1, tau2, 1, r(0))
        + op(MODEL_EXCHANGE, 0) + op(DIRECTIONAL, 1, 1, 0, tau1, q1, r(1.0)) + op(LOGGING, 2, 0, 3, 1)
        + op(OTHER_TYPES, 1, 1, 0) + op(OTHER_TYPES, 2, 1, 0) + step(0.0) + step(-1.0) + step("nan"),
    }


CONTROLLER_SEEDS = {
    # hanging down at rest: the kick and the energy pump (swing-up mode)
    "swing_up": bytes([CS_READY]) + simulate([(0.0, 3.14159265358979, 0.0, 0.0)] * 3 + [(0.1, 3.0, 0.5, 1.0)], 9)
    + get_real(C_OUTPUTS) + op(OTHER_TYPES, 0, 1, 0) + op(TERMINATE) + get_real([C_TAU1]) + op(RESET),
    # near upright: the LQR (balance mode), then out of its range again
    "balance": bytes([CS_READY]) + simulate([(0.0, 0.1, 0.0, 0.0), (0.0, -0.1, 0.5, -0.5), (0.0, 1.0, 0.0, 0.0)], 0)
    + get_real([C_TAU1, ENERGY_ERROR]) + op(OTHER_TYPES, 0, 1, 0),
    "tunable_u_max": bytes([CS_READY]) + set_real([(U_MAX, 0.5)]) + simulate([(0.0, 3.0, 0.0, 0.0)], 0)
    + get_real([C_TAU1]) + set_real([(U_MAX, "nan")]) + step(0.01) + set_real([(U_MAX, -1.0)]) + step(0.01),
    "setup_parameters": bytes([CS_FRESH]) + set_real([(C_M1, 2.0), (C_L, 1.0), (C_M_ROD, 0.1), (R_TAU1, 1.0)])
    + op(SETUP, 3, r(1e-6), r(0.0), r(10.0)) + op(ENTER_INIT) + op(EXIT_INIT) + get_real([K_Q1, K_Q2, K_QD1, K_QD2])
    + step(0.5) + step(100.0),
    "bad_parameters": bytes([CS_FRESH]) + set_real([(R_TAU1, 0.0), (C_L, -1.0), (THETA_CATCH, 1.0), (C_G, "inf")])
    + op(ENTER_INIT) + op(EXIT_INIT) + get_real([K_Q1, C_TAU1]) + op(RESET) + set_real([(C_M2, 0.0)])
    + op(ENTER_INIT) + op(EXIT_INIT),
    "bad_inputs": bytes([CS_READY]) + set_real([(C_Q1, "nan"), (C_Q2, "inf"), (C_QD1, 1e300)]) + step(0.01)
    + get_real([C_TAU1, ENERGY_ERROR]) + set_real([(C_Q2, 1e154), (C_QD2, -1e154)]) + step(0.01),
    "state_round_trip": bytes([CS_READY]) + simulate([(0.0, 3.0, 0.0, 0.0)], 4) + fmu_state(0, 0) + fmu_state(3, 0)
    + simulate([(0.0, 0.1, 0.0, 0.0)], 4) + fmu_state(1, 0) + fmu_state(5, 1) + fmu_state(2, 0),
    **controller_life_cycle_seeds(q1=C_Q1, q2=C_Q2, tau1=C_TAU1, tau2=C_TAU2),
}

CONTROLLER_REGRESSIONS = {
    # the twin of fmu_state_nan_state_value: a checksum-valid state with the input q2 = NaN must be refused
    "fmu_state_nan_input": bytes([CS_READY]) + fmu_state(0, 0) + fmu_state(3, 0)
    + fmu_state(4, 1, 1, 0b11, *field_edit(7 + C_Q2, *r("nan"))) + fmu_state(1, 1) + get_real([C_Q2, C_TAU1]),
}

# ---- CartDoublePoleController through fuzz_fmi2.c (its value references:
# fmu_src/cartdoublepole_controller/modelDescription.xml)

D_M1, D_M2, D_M3, D_M_ROD2, D_M_ROD3, D_L2, D_L3, D_G, D_FP, D_FA2, D_FA3, D_U_MAX = range(12)
D_R_TAU1 = 18
D_Q1, D_Q2, D_Q3, D_QD1, D_QD2, D_QD3, D_TAU1, D_TAU2, D_TAU3 = range(19, 28)
D_GAINS = list(range(28, 34))   # K_q1 .. K_qd3

DOUBLE_CONTROLLER_SEEDS = {
    # near upright: the LQR, then far from upright (the limit u_max)
    "balance": bytes([CS_READY]) + simulate([(0.0, 0.05, -0.05, 0.0, 0.0, 0.0), (0.1, 0.1, 0.0, 0.5, -0.5, 0.2),
                                             (0.0, 3.0, -3.0, 0.0, 0.0, 0.0)], 0)
    + get_real([D_TAU1, D_TAU2, D_TAU3, *D_GAINS]) + op(TERMINATE) + get_real([D_TAU1]) + op(RESET),
    "tunable_u_max": bytes([CS_READY]) + set_real([(D_U_MAX, 0.5)]) + simulate([(0.0, 0.3, 0.0, 0.0, 0.0, 0.0)], 0)
    + get_real([D_TAU1]) + set_real([(D_U_MAX, "nan")]) + step(0.01) + set_real([(D_U_MAX, -1.0)]) + step(0.01),
    "setup_parameters": bytes([CS_FRESH]) + set_real([(D_M1, 2.0), (D_L2, 1.0), (D_M_ROD3, 0.1), (D_R_TAU1, 1.0)])
    + op(SETUP, 3, r(1e-6), r(0.0), r(10.0)) + op(ENTER_INIT) + op(EXIT_INIT) + get_real(D_GAINS)
    + step(0.5) + step(100.0),
    "bad_parameters": bytes([CS_FRESH]) + set_real([(D_R_TAU1, 0.0), (D_L3, -1.0), (D_FA2, "nan"), (D_G, "inf")])
    + op(ENTER_INIT) + op(EXIT_INIT) + get_real([D_GAINS[0], D_TAU1]) + op(RESET) + set_real([(D_M3, 0.0)])
    + op(ENTER_INIT) + op(EXIT_INIT),
    "bad_inputs": bytes([CS_READY]) + set_real([(D_Q1, "nan"), (D_Q2, "inf"), (D_QD1, 1e300)]) + step(0.01)
    + get_real([D_TAU1]) + set_real([(D_Q3, 1e154), (D_QD3, -1e154)]) + step(0.01),
    "state_round_trip": bytes([CS_READY]) + simulate([(0.0, 0.2, -0.1, 0.0, 0.0, 0.0)], 4) + fmu_state(0, 0)
    + fmu_state(3, 0) + simulate([(0.0, 0.1, 0.0, 0.0, 0.0, 0.0)], 4) + fmu_state(1, 0) + fmu_state(5, 1)
    + fmu_state(2, 0),
    **controller_life_cycle_seeds(q1=D_Q1, q2=D_Q2, tau1=D_TAU1, tau2=D_TAU2),
}

DOUBLE_CONTROLLER_REGRESSIONS = {
    # the controller's twin of fmu_state_nan_input: a checksum-valid state with the input q3 = NaN is refused
    "fmu_state_nan_input": bytes([CS_READY]) + fmu_state(0, 0) + fmu_state(3, 0)
    + fmu_state(4, 1, 1, 0b11, *field_edit(7 + D_Q3, *r("nan"))) + fmu_state(1, 1) + get_real([D_Q3, D_TAU1]),
}

# ---- CartPole through fuzz_fmi3.c (FMI 3.0 value references: Float64 as in FMI 2.0, then the
# Enumeration integrator (Int64), then time)

M_ROD, INTEGRATOR, TIME = 24, 25, 26
F3_INSTANTIATE, F3_FREE, F3_ENTER_INIT, F3_EXIT_INIT, F3_TERMINATE, F3_RESET, F3_LOGGING = range(7)
F3_GET, F3_SET, F3_INTEGERS, F3_OTHER_TYPES, F3_STATE = 7, 8, 10, 11, 12
F3_DIRECTIONAL, F3_ADJOINT, F3_ME, F3_DO_STEP, F3_EVENTS, F3_UNSUPPORTED, F3_SIMULATE, F3_FAIL_ALLOCATION = \
    range(14, 22)
# first byte: bits 0-1 the interface, bit 2 initialize, bit 3 then continuous-time mode (ME) or step mode (CS
# with event mode)
ME3, CS3, CSE3 = 0, 1, 2   # the interfaces: Model Exchange, Co-Simulation, Co-Simulation with event mode
ME3_FRESH, CS3_FRESH, CSE3_FRESH = ME3, CS3, CSE3
ME3_READY, CS3_READY, CSE3_EVENT_MODE, CSE3_STEP_MODE = 0b1100, 0b0101, 0b0110, 0b1110
# fuzz_fmi3.c's INT64 table, by position
INT64 = {1: 0, 2: 1, 0: 2, 3: 3, -1: 4, "max": 5, "min": 6, 2**31: 7, -2**31 - 1: 8}
# op_integers: bit 0 set, bits 6-7 the type (and nValues = n), bit 1 NULL values, bit 2 nValues wrong
GET_INT64, SET_INT64, GET_INT32, SET_INT32, GET_BOOLEAN, SET_BOOLEAN = 0x00, 0x01, 0x40, 0x41, 0x80, 0x81
# op_events
ENTER_EVENT_MODE, UPDATE_DISCRETE_STATES, ENTER_CONTINUOUS_TIME_MODE, ENTER_STEP_MODE = range(4)


def get3(vrs, flags=0, slot=0) -> bytes:
    return op(F3_GET, bytes([count(len(vrs)), flags, *vrs]), slot=slot)


def set3(pairs, flags=0, slot=0) -> bytes:
    return op(F3_SET, bytes([count(len(pairs)), flags]) + b"".join(bytes([vr]) + r(x) for vr, x in pairs), slot=slot)


def integers(which, pairs) -> bytes:
    return op(F3_INTEGERS, which, count(len(pairs)), *(b for vr, x in pairs for b in (vr, INT64[x])))


def step3(h, mode=0, t=None) -> bytes:
    return op(F3_DO_STEP, mode, *([r(t)] if t is not None else []), r(h))


def simulate3(inputs, co_simulation=True, step_byte=0) -> bytes:
    body = bytes([len(inputs) - 1])
    for tau1, tau2 in inputs:
        body += r(tau1) + r(tau2) + (bytes([step_byte]) if co_simulation else b"")
    return op(F3_SIMULATE, body)


def me3(which, *parts) -> bytes:
    """an op_model_exchange call with the four (unused or set) states first"""
    return op(F3_ME, which, *(parts or (r(0.0),) * 4))


def derivative(code, unknowns, knowns, seeds, flags=0) -> bytes:
    return op(code, count(len(unknowns)), count(len(knowns)), flags, *unknowns, *knowns, *(r(x) for x in seeds))


def state3(which, index=0, *extra: int, slot=0) -> bytes:
    return op(F3_STATE, which, index, *extra, slot=slot)


def init3(flags=0, tolerance=0.0, start=0.0, stop=0.0, slot=0) -> bytes:
    return op(F3_ENTER_INIT, flags, r(tolerance), r(start), r(stop), slot=slot) + op(F3_EXIT_INIT, slot=slot)


STATE_VRS, DERIVATIVE_VRS = [Q1, Q2, QD1, QD2], [DER_Q1, DER_Q2, DER_QD1, DER_QD2]
FMI3_SEEDS = {
    "me_steps": bytes([ME3_READY]) + simulate3([(1.0, 0.0), (2.0, 0.0), (0.0, 1.0)], co_simulation=False)
    + me3(5) + me3(7) + me3(8) + get3([*DERIVATIVE_VRS, E, TIME]) + me3(2) + me3(0) + me3(1),
    "cs_steps": bytes([CS3_READY]) + simulate3([(1.0, 0.0), (-1.0, 0.5), (0.5, 0.0), (0.0, 0.0)], step_byte=9)
    + get3([Q1, Q2, QD1, QD2, E, TIP_X, TIP_Y, TIME]) + op(F3_TERMINATE) + get3([E, TIME]) + op(F3_RESET),
    "cs_event_mode": bytes([CSE3_EVENT_MODE]) + op(F3_EVENTS, UPDATE_DISCRETE_STATES) + set3([(TAU1, 1.0)])
    + op(F3_EVENTS, ENTER_STEP_MODE) + step3(0.1) + op(F3_EVENTS, ENTER_EVENT_MODE) + set3([(TAU1, -1.0)])
    + op(F3_EVENTS, UPDATE_DISCRETE_STATES) + op(F3_EVENTS, ENTER_CONTINUOUS_TIME_MODE)
    + op(F3_EVENTS, ENTER_STEP_MODE) + simulate3([(0.5, 0.0)] * 3, step_byte=4) + get3([Q2, E, TIME]),
    "cs_without_event_mode": bytes([CS3_READY]) + op(F3_EVENTS, ENTER_EVENT_MODE)
    + op(F3_EVENTS, UPDATE_DISCRETE_STATES) + op(F3_EVENTS, ENTER_STEP_MODE) + step3(0.01) + me3(0) + me3(5),
    "me_event_mode": bytes([ME3_FRESH]) + init3() + op(F3_EVENTS, UPDATE_DISCRETE_STATES)
    + op(F3_EVENTS, UPDATE_DISCRETE_STATES | 0x30) + set3([(TAU1, 2.0)]) + op(F3_EVENTS, ENTER_CONTINUOUS_TIME_MODE)
    + me3(3, r(0.0), r(0.0), r(0.0), r(0.0), r(0.5)) + me3(4, r(0.1), r(3.0), r(1.0), r(-2.0)) + me3(5)
    + me3(0x40 | 2) + op(F3_EVENTS, ENTER_EVENT_MODE) + op(F3_EVENTS, ENTER_STEP_MODE) + step3(0.01),
    "setup_parameters": bytes([CS3_FRESH]) + set3([(M1, 2.0), (L, 1.0), (RTOL, 1e-6), (Q2, 3.0)])
    + integers(SET_INT64, [(INTEGRATOR, 2)]) + init3(3, 1e-6, 0.0, 10.0) + integers(GET_INT64, [(INTEGRATOR, 0)])
    + step3(0.5) + step3(0.5) + step3(100.0),
    "integrator_enumeration": bytes([ME3_FRESH]) + integers(GET_INT64, [(INTEGRATOR, 0)])
    + integers(SET_INT64, [(INTEGRATOR, 3)]) + integers(SET_INT64, [(INTEGRATOR, "max")])
    + integers(SET_INT64, [(INTEGRATOR, 2**31)]) + integers(SET_INT32, [(INTEGRATOR, 1)])
    + integers(GET_BOOLEAN, [(INTEGRATOR, 1)]) + integers(SET_INT64 | 0x04, [(INTEGRATOR, 1)])
    + integers(SET_INT64, [(INTEGRATOR, 0)]) + init3() + integers(GET_INT64, [(INTEGRATOR, 0), (M1, 0)]),
    "bad_parameters": bytes([ME3_FRESH]) + set3([(M1, 0.0), (L, -1.0), (FA, "nan"), (G, "inf")]) + init3()
    + get3([M1, Q1]) + op(F3_RESET) + init3() + set3([(M_ROD, -1.0)]),
    "sizes_and_nulls": bytes([CS3_READY]) + get3([Q1, Q2], flags=0x04) + get3([Q1], flags=0x0C) + get3([Q1], 1)
    + get3([Q1], 2) + get3([29, 200, TIME]) + set3([(TIME, 1.0)]) + set3([(E, 1.0)]) + set3([(TAU1, 1.0)], 0x04)
    + set3([(TAU1, "nan")]) + set3([(M1, 1.0)]) + set3([], 2) + get3([], 3),
    "other_types": bytes([CS3_READY]) + b"".join(op(F3_OTHER_TYPES, k, 1, (Q1, INTEGRATOR, TIME, 29)[k % 4])
                                                  for k in range(28)) + op(F3_OTHER_TYPES, 0x80 | 14, 2)
    + op(F3_OTHER_TYPES, 12, 0),
    "directional": bytes([ME3_READY]) + derivative(F3_DIRECTIONAL, [*DERIVATIVE_VRS, E], [Q2, TAU1], [1.0, 0.5])
    + derivative(F3_DIRECTIONAL, [DER_QD1], [M1], [1.0]) + derivative(F3_DIRECTIONAL, [DER_QD1], [Q1], ["nan"])
    + derivative(F3_DIRECTIONAL, [DER_QD1], [Q1], [1.0], flags=0x40)
    + derivative(F3_DIRECTIONAL, [TIME], [QD2], [1.0]),
    "adjoint": bytes([CS3_READY]) + derivative(F3_ADJOINT, [DER_QD1, DER_QD2, E], [*STATE_VRS, TAU1, TAU2],
                                               [1.0, 0.5, 2.0])
    + derivative(F3_ADJOINT, [E], [TAU2], [1.0], flags=0x40) + derivative(F3_ADJOINT, [E], [E], [1.0])
    + derivative(F3_ADJOINT, [DER_Q1], [QD1], [1e300]) + derivative(F3_ADJOINT, [E], [Q1], [1.0], flags=0x04),
    "state_round_trip": bytes([CS3_READY]) + simulate3([(1.0, 0.0), (0.0, 0.0)], step_byte=4) + state3(0, 0)
    + state3(3, 0) + simulate3([(2.0, 0.0)], step_byte=4) + state3(1, 0) + state3(5, 1) + state3(2, 0)
    + get3([Q1, TIME]),
    "state_mutated": bytes([CS3_READY]) + state3(0, 1) + state3(3, 1)
    + state3(4, 2, 3, 0b11, 60, 130, *r("nan"), 20, 200, 1, 0, 0, 0, 30, 10, 99) + state3(1, 2) + get3([Q1, Q2, E])
    + step3(0.01),
    "state_between_interfaces": bytes([ME3_READY]) + op(F3_INSTANTIATE, CS3, 0, slot=1) + state3(0, 0)
    + state3(3, 0) + state3(5, 0, slot=1) + state3(1, 0, slot=1) + op(F3_ENTER_INIT, 0, 0, 0, 0, slot=1)
    + state3(1, 0, slot=1) + get3([Q2, E], slot=1) + state3(0x80 | 0, 1) + state3(0x80 | 1, 1),
    "failing_allocations": bytes([CS3_READY]) + op(F3_FAIL_ALLOCATION, 0) + state3(0, 0)
    + op(F3_FAIL_ALLOCATION, 1) + state3(0, 1) + state3(3, 1) + op(F3_FAIL_ALLOCATION, 0) + state3(5, 2)
    + op(F3_INSTANTIATE, 0x80 | CS3, 0, slot=1) + op(F3_INSTANTIATE, 0x80 | ME3, 1, slot=1)
    + op(F3_INSTANTIATE, 0x80 | CSE3, 2, slot=1) + op(F3_INSTANTIATE, CS3, 0, slot=1)
    + op(F3_FAIL_ALLOCATION, 0, slot=1) + state3(0, 3, slot=1) + op(F3_FAIL_ALLOCATION, 0, slot=1)
    + state3(5, 3, slot=1) + op(F3_RESET, slot=1),
    "instantiate_variants": bytes([CS3_FRESH]) + op(F3_INSTANTIATE, 0x20 | ME3, 0, slot=1)
    + op(F3_INSTANTIATE, CS3, 0x10, slot=1) + op(F3_INSTANTIATE, 0x18 | CS3, 0, slot=1)
    + op(F3_INSTANTIATE, 0x10 | ME3, 0, slot=1) + op(F3_INSTANTIATE, CS3, 0x60, slot=1)
    + op(F3_INSTANTIATE, 0x40 | CS3, 0, slot=1) + get3([200], slot=1)
    + op(F3_INSTANTIATE, CSE3, 0b101, slot=1) + get3([200], slot=1) + op(F3_FREE, slot=1)
    + get3([Q1], slot=1),
    "wrong_states": bytes([ME3_FRESH]) + op(F3_EXIT_INIT) + me3(5) + step3(0.01) + op(F3_TERMINATE)
    + op(F3_EVENTS, ENTER_EVENT_MODE) + get3([Q1]) + init3() + op(F3_ENTER_INIT, 0, 0, 0, 0)
    + op(F3_EVENTS, ENTER_STEP_MODE) + op(F3_TERMINATE) + set3([(TAU1, 1.0)]) + me3(4) + op(F3_RESET)
    + me3(0) + me3(1) + me3(8),
    "logging_and_unsupported": bytes([ME3_READY]) + op(F3_LOGGING, 2, 0, 3, 1) + op(F3_LOGGING, 1, 4, 1)
    + op(F3_LOGGING, 0, 0) + op(F3_LOGGING, 1, 0, 2) + op(F3_UNSUPPORTED, 0) + op(F3_UNSUPPORTED, 1)
    + op(F3_UNSUPPORTED, 2) + op(F3_UNSUPPORTED, 3, Q1) + op(F3_UNSUPPORTED, 4, E) + op(F3_UNSUPPORTED, 5, 0, r(1.0))
    + me3(9) + me3(0x80 | 9, 0),
    "step_sizes": bytes([CS3_READY]) + step3(0.0) + step3(-0.01) + step3("nan") + step3("inf") + step3(1e-300)
    + step3(0.01, 1, 1.0) + step3(0.01, 2, 5.0) + step3(0.01, 0x08) + step3(0.01, 0x20) + step3(1e6),
    "huge_values": bytes([CS3_READY]) + set3([(TAU1, 1e300), (TAU2, 1e154)]) + get3([E]) + step3(1.0)
    + get3([Q1, E]) + op(F3_RESET) + set3([(QD2, 1e15)]) + init3() + derivative(F3_DIRECTIONAL, [E], [QD2], [1.0]),
}

FMI3_REGRESSIONS = {
    # the FMI 3.0 twins of fmu_state_nan_state_value and fmu_state_nan_last_successful_time
    "fmu_state_nan_state_value": bytes([CS3_READY]) + state3(0, 0) + state3(3, 0)
    + state3(4, 1, 2, 0b11, *field_edit(0, TERMINATED_BIT), *field_edit(7 + Q2, *r("nan"))) + state3(1, 1)
    + get3([Q2]),
    "fmu_state_nan_time": bytes([CS3_READY]) + state3(0, 0) + state3(3, 0)
    + state3(4, 1, 2, 0b11, *field_edit(2, *r("nan")), *field_edit(6, *r("inf"))) + state3(1, 1) + get3([TIME])
    + step3(0.01),
    # a false alarm of the harness: a state saved in event mode (Co-Simulation with event mode) serialized by a
    # Co-Simulation instance without event mode, which rightly does not take it back
    "harness_event_mode_state_without_event_mode": bytes([CSE3_EVENT_MODE]) + state3(0, 0)
    + op(F3_INSTANTIATE, CS3, 0, slot=1) + state3(3, 0, slot=1) + state3(5, 0, slot=1) + state3(3, 0),
    # found by the fuzzer (open: see tests/fuzz/README.md): finite seeds whose sum seed^T J overflows came back as
    # an infinite adjoint derivative with fmi3OK
    "adjoint_derivative_overflows": bytes([CS3_READY])
    + derivative(F3_ADJOINT, [DER_QD2], [Q2], [-1.7976931348623157e308]),
}

HARNESS_INPUTS = [("corpus", SEEDS), ("regressions", REGRESSIONS), ("fmi3/corpus", FMI3_SEEDS),
                  ("fmi3/regressions", FMI3_REGRESSIONS), ("controller/corpus", CONTROLLER_SEEDS),
                  ("controller/regressions", CONTROLLER_REGRESSIONS),
                  ("double_controller/corpus", DOUBLE_CONTROLLER_SEEDS),
                  ("double_controller/regressions", DOUBLE_CONTROLLER_REGRESSIONS)]


def main() -> None:
    for folder, inputs in HARNESS_INPUTS:
        out = HERE / folder
        out.mkdir(parents=True, exist_ok=True)
        for name, data in inputs.items():
            (out / name).write_bytes(data)
        print(f"wrote {len(inputs)} inputs to {out}")


if __name__ == "__main__":
    main()
