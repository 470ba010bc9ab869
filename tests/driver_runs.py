"""What tests/test_windows.py and tests/test_aarch64.py compare alike: two runs of tests/c/win_driver.c
on one FMU, each against the binary of another platform (a native x86_64 run and a foreign one, under
wine or qemu), their FMU states saved on one platform and restored on the other."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Callable

from fmu_state_support import parse_state  # the documented FMU state format

# the integrator's step-size proposal, its controller's last error and the stiffness test's counters
# come from estimates that cancel most digits (the difference of two solutions, of two stages): a
# libm difference of 1e-16 between platforms shows there as ~1e-5 relative, or as a counter reset on
# one platform and not the other; they steer only step sizes and warnings
HEURISTICS = ("integrator_step", "integrator_error", "stiff_hits", "nonstiff_hits")


def largest_difference(native: dict[str, list], foreign: dict[str, list], plant: bool,
                       native_state: Path, foreign_state: Path,
                       native_from_foreign: Callable[[], dict[str, list]]) -> float:
    """The largest relative difference (to 1 for small values) between the outputs of the native run
    and the foreign one, after asserting what must agree exactly: the same lines, no failures, and for
    a plant the FMU state's format, header and integers; the foreign binary restored from the native
    state goes on as the native one did from its own, and the native one (native_from_foreign: a run
    that loads the foreign state) as the foreign one did."""
    a, b = native, foreign
    assert a.keys() | ({"restored_final 10"} if plant else set()) == b.keys() and len(a) > 10
    assert a["failures"] == b["failures"] == ["0"]
    worst = 0.0

    def compare(key: str, x: list, y: list) -> None:
        nonlocal worst
        assert len(x) == len(y) > 0, key
        for u, v in zip(map(float, x), map(float, y)):
            worst = max(worst, abs(u - v) / max(1.0, abs(u)))

    if plant:
        assert "cs 10" in a, sorted(a)   # the 10 s Co-Simulation run is there
        assert a["state_round_trip"] == b["state_round_trip"] == ["identical"]
        # the portable format: the states at 5 s have the same layout, header and integers on both,
        # their Real values (the result of 500 integrator steps) agree as the outputs do
        assert native_state.read_bytes().hex() == a["state_hex"][0]
        assert foreign_state.read_bytes().hex() == b["state_hex"][0]
        assert int(a["state_bytes"][0]) == native_state.stat().st_size > 100
        saved = {"native": parse_state(native_state.read_bytes()), "foreign": parse_state(foreign_state.read_bytes())}
        fields = [f.name for f in dataclasses.fields(saved["native"]) if f.name not in ("reals", "crc", *HEURISTICS)]
        for field in fields:
            assert getattr(saved["native"], field) == getattr(saved["foreign"], field), field
        for field in HEURISTICS[:2]:
            u, v = getattr(saved["native"], field), getattr(saved["foreign"], field)
            assert u > 0 and abs(u - v) <= 1e-3 * u, (field, u, v)
        assert all(getattr(saved[p], "stiff_hits") < 15 for p in saved)  # neither found the swing stiff
        compare("state reals", saved["native"].reals, saved["foreign"].reals)
        # the foreign binary, restored from the native bytes, goes on to 10 s as the native one did
        compare("restored_final (foreign from the native state)", a["cs 10"], b["restored_final 10"])
        c = native_from_foreign()
        compare("restored_final (native from the foreign state)", b["cs 10"], c["restored_final 10"])
        assert {k: v for k, v in c.items() if k != "restored_final 10"} == a   # the same run again
    for key, values in a.items():
        if key.startswith(("state_", "failures")):
            continue
        if key.startswith("integers"):
            assert values == b[key], key   # a mode: integers agree exactly
            continue
        compare(key, values, b[key])
    return worst
