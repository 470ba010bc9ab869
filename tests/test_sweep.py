"""examples/sweep.py: a sweep on dask.distributed (LocalCluster, 2 worker processes)
returns exactly the numbers of a serial run of the same cases, records a case the FMU
refuses as a failed row with the FMU's message, reuses each worker's FMU instances,
and writes its table and plot."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest

import sweep  # examples/sweep.py

ROOT = Path(__file__).resolve().parents[1]

# short runs: the default swing-up is caught at about 3.7 s
SETTINGS = sweep.Settings(loop="closed", stop_time=5.0, step=0.01)
CASES = [
    {},                                   # defaults: hanging at rest, caught upright
    {"m1": -1.0},                         # refused by the FMUs: a failed row, not a failed sweep
    {"m2": 0.3, "l": 0.4},
    {"m2": 1.0, "l": 1.0},                # slower: not caught within 5 s
    {"q2": 3.0, "qd2": 0.5},
    {"fp": 0.5, "q1": 0.2},
    {"l": 0.8},
    {"m2": 0.7, "g": 9.0},
]


def same(a, b) -> bool:
    """Equal, NaN equal to NaN: the comparison of 'exactly the same numbers'."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


@pytest.fixture(scope="module")
def fmus(fmu_path):
    controller = fmu_path.parent / "CartPoleController.fmu"
    assert controller.exists(), "build.py builds the controller FMU beside the plant"
    return fmu_path, controller


@pytest.fixture(scope="module")
def serial_rows(fmus):
    return sweep.run_serial(CASES, SETTINGS, *fmus)


def test_serial_run_swings_up_and_reports_the_refused_case(serial_rows):
    assert [r["case"] for r in serial_rows] == list(range(len(CASES)))
    default = serial_rows[0]
    assert default["success"] and default["error"] == ""
    assert 3.5 < default["swing_up_time"] < 4.0
    assert abs(sweep.wrap(default["final_q2"])) < sweep.CATCH_ANGLE
    # upright, nearly at rest: E ~ m2 g l (potential zero at pivot height)
    assert default["final_E"] == pytest.approx(0.5 * 9.81 * 0.5, rel=1e-2)

    refused = serial_rows[1]
    assert refused["success"] is False
    assert "m1 = -1" in refused["error"] and "cart mass" in refused["error"]
    assert math.isnan(refused["final_q2"]) and math.isnan(refused["swing_up_time"])
    # the case after a refused one starts clean (fmi2Reset): the same run as without it
    assert serial_rows[2]["success"] and serial_rows[2]["error"] == ""

    slow = serial_rows[3]
    assert slow["error"] == "" and slow["success"] is False and math.isnan(slow["swing_up_time"])


def test_instances_are_reset_not_rebuilt(fmus):
    """Running the default case again on the same Simulator, after other cases and a
    refused one, gives the very same numbers: fmi2Reset leaves nothing behind."""
    simulator = sweep.Simulator(*fmus)
    try:
        first = simulator.run({}, SETTINGS)
        simulator.run({"m1": -1.0}, SETTINGS)
        simulator.run({"m2": 1.0, "l": 1.0}, SETTINGS)
        again = simulator.run({}, SETTINGS)
    finally:
        simulator.close()
    assert all(same(first[k], again[k]) for k in first)
    assert simulator.runs == 4


def test_distributed_run_equals_serial_run(fmus, serial_rows):
    pytest.importorskip("distributed")
    rows = sweep.run_distributed(CASES, SETTINGS, workers=2, plant_fmu=fmus[0], controller_fmu=fmus[1],
                                 progress=False)
    assert [r["case"] for r in rows] == list(range(len(CASES)))
    for serial, distributed in zip(serial_rows, rows):
        diff = {k: (serial[k], distributed[k]) for k in serial if not same(serial[k], distributed[k])}
        assert not diff, f"case {serial['case']}: {diff}"
    # each worker reuses its instances: some worker ran several cases on one Simulator
    assert max(r["worker_runs"] for r in rows) >= 2
    assert "m1 = -1" in rows[1]["error"]


def test_table_and_plot(serial_rows, tmp_path):
    path = sweep.write_csv(serial_rows, tmp_path / "sweep.csv")
    with open(path) as f:
        table = list(csv.DictReader(f))
    assert len(table) == len(CASES)
    assert table[1]["success"] == "False" and "m1 = -1" in table[1]["error"]
    assert float(table[0]["swing_up_time"]) == serial_rows[0]["swing_up_time"]   # repr: exact round trip
    png = sweep.plot(serial_rows, ["m2", "l"], tmp_path / "sweep.png", "test")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.python_only
def test_cases():
    grid = sweep.grid_cases({"m2": [0.2, 0.4], "l": [0.3, 0.5, 0.7]}, {"q2": 3.0})
    assert len(grid) == 6 and grid[1] == {"q2": 3.0, "m2": 0.2, "l": 0.5}
    a = sweep.random_cases(5, {"m2": (0.2, 1.0)}, seed=3)
    assert a == sweep.random_cases(5, {"m2": (0.2, 1.0)}, seed=3)
    assert all(0.2 <= c["m2"] <= 1.0 for c in a)
    with pytest.raises(ValueError):
        sweep._range("nope=1:2")
