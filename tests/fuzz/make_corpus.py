"""Write the seed corpus of the FMI fuzz harness (tests/fuzz/corpus/): one file per
scenario, in the byte language of fuzz_fmi2.c, so the fuzzer starts from inputs that
reach every part of the FMU; and the hand-written regression inputs of
tests/fuzz/regressions/ (crash inputs the fuzzer writes are copied there as they are).
Run it again after changing the harness's encoding:

    python tests/fuzz/make_corpus.py
"""

from __future__ import annotations

import struct
from pathlib import Path

HERE = Path(__file__).resolve().parent

# fuzz_fmi2.c's SPECIAL table, by position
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


def op(code: int, *parts: bytes | int, slot: int = 0) -> bytes:
    out = bytes([code | (0x80 if slot else 0)])
    for p in parts:
        out += bytes([p]) if isinstance(p, int) else p
    return out


def set_real(pairs, slot=0) -> bytes:
    body = bytes([len(pairs), 0])
    for vr, x in pairs:
        body += bytes([vr]) + r(x)
    return op(SET_REAL, body, slot=slot)


def get_real(vrs, slot=0, flags=0) -> bytes:
    return op(GET_REAL, bytes([len(vrs), flags] + list(vrs)), slot=slot)


def step(h, mode=0, t=None) -> bytes:
    return op(DO_STEP, mode, *( [r(t)] if t is not None else []), r(h))


def simulate(inputs, step_byte=0) -> bytes:
    body = bytes([len(inputs) - 1])
    for tau1, tau2 in inputs:
        body += r(tau1) + r(tau2) + bytes([step_byte])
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


def main() -> None:
    for folder, inputs in (("corpus", SEEDS), ("regressions", REGRESSIONS)):
        out = HERE / folder
        out.mkdir(exist_ok=True)
        for name, data in inputs.items():
            (out / name).write_bytes(data)
        print(f"wrote {len(inputs)} inputs to {out}")


if __name__ == "__main__":
    main()
