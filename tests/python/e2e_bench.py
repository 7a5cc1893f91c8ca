"""A bench without a table, end to end: rigd with ``table: none`` (rig-sim serves its table,
rigd does not connect to it), the INS on rig-sim's surface plate. Status says there is no
table, every table command is refused with what to do, a procedure that moves the table is
refused at validation, and methods 2, 3 and 4 by hand run to their results with the scripted
operator (about 30 s).
Run by ctest as ``e2e.bench`` (labels e2e, slow):

    PYTHONPATH=python:tests/python /usr/bin/python3 -m pytest tests/python/e2e_bench.py
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path
from typing import Any, Callable, Iterator

import pytest

import rigclient
from e2e_by_hand import FAST, PLACE, PROCEDURES, TURN_184, measurement, step
from rig_under_test import BIN_DIR, RigUnderTest, running
from scripted_operator import ScriptedOperator

RIGCTL_BIN = Path(os.environ.get("RIGCTL_BIN", BIN_DIR / "rigctl"))
NO_TABLE = "this rig has no table (table: none in its configuration)"


@pytest.fixture(scope="module")
def bench() -> Iterator[RigUnderTest]:
    """rig-sim and rigd with table: none; RIGD_SOCKET points at this rigd meanwhile. The
    methods by hand upload the neutral set first: the INS needs no compensation before."""
    with running(RigUnderTest(table=False), compensate=False) as rig:
        yield rig


def rigctl(bench: RigUnderTest, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(RIGCTL_BIN), *args, "--socket", str(bench.socket)],
                          capture_output=True, text=True, timeout=30, check=False)  # fmt: skip


def test_status_says_there_is_no_table_not_a_fault(bench: RigUnderTest) -> None:
    with rigclient.connect(name="pytest-bench") as rig:
        status: dict[str, Any] = dict(rig.status())
    table = status["table"]
    assert table["present"] is False and table["state"] == "none", table
    assert table["unreachable"] is None and "axes" not in table, table
    assert status["supervisor"]["motion_allowed"] is False
    assert NO_TABLE in status["supervisor"]["refusal"]
    shown = rigctl(bench, "status")
    assert shown.returncode == 0, shown.stderr
    assert "table      none (table: none in rigd's configuration" in shown.stdout, shown.stdout
    assert "NOT connected" not in shown.stdout


def test_table_commands_are_refused_naming_the_configuration(bench: RigUnderTest) -> None:
    with rigclient.connect(name="pytest-bench") as rig:
        commands: list[Callable[[], object]] = [
            lambda: rig.enable(True), lambda: rig.hold(), lambda: rig.fault_reset(),
            lambda: rig.rate("inner", 10),
            lambda: rig.move(pose={"roll": 0, "pitch": 0, "heading": 90})]  # fmt: skip
        for command in commands:
            with pytest.raises(rigclient.SafetyRefusal) as refused:
                command()
            assert NO_TABLE in str(refused.value) and "manual fixtures run" in str(refused.value)
        with pytest.raises(rigclient.ProcedureInvalid) as invalid:
            rig.start(PROCEDURES / "method2-level-reversal.yaml")
        assert ("this procedure needs the table, and the rig has none (table: none in its "
                "configuration)") in str(invalid.value)  # fmt: skip
    moved = rigctl(bench, "move", "--pose", "0,0,90")
    assert moved.returncode != 0
    assert NO_TABLE in moved.stderr, moved.stderr


def test_method2_on_the_surface_plate_runs_to_its_result(bench: RigUnderTest) -> None:
    operator = ScriptedOperator(bench.control, [PLACE, TURN_184])
    operator.start()
    with rigclient.connect(name="pytest-bench-run") as rig:
        started = rig.start(PROCEDURES / "method2-surface-plate.yaml", **FAST)
        try:
            result: dict[str, Any] = dict(rig.wait(started["session"], timeout=120))
        except rigclient.RunFailed as failed:
            result = dict(failed.result)
    operator.join()
    assert result["outcome"] == "pass", result.get("reason")
    assert [a for _, a in operator.answered] == [PLACE, TURN_184]
    turned = measurement(step(result, "prompt surface-plate roll 0 pitch 0 heading 180 (station "
                                      "h180)"), "turned_deg")  # fmt: skip
    assert turned["value"] == pytest.approx(176, abs=0.1)
    truth = bench.sim("truth")["ins"]["misalignment_deg"]
    m2 = result["methods"]["m2"]
    assert m2["misalignment_deg"]["roll"] == pytest.approx(truth[0], abs=0.02)
    assert m2["misalignment_deg"]["pitch"] == pytest.approx(truth[1], abs=0.02)
    for capture in result["captures"]:
        assert capture["fixture"] == "surface-plate" and capture["axes_deg"] is None, capture
    assert bench.sim("state")["relay"]["coil"] is False  # teardown powered it off
    bench.sim("fixture.table", seconds=0)


AXES = ("roll", "pitch", "yaw")


@pytest.mark.parametrize(
    "procedure, name, script",
    [("method3-standing-reversal-by-hand.yaml", "m3",
      [{"do": "place", "fixture": "surface-plate", "pitch": 90, "seconds": 1},
       {"do": "turn", "heading": 180, "seconds": 1}]),
     ("method4-airframe.yaml", "m4",
      [{"do": "place", "fixture": "airframe", "seconds": 1},
       {"do": "turn", "roll": 180, "seconds": 1}])])  # fmt: skip
def test_methods_3_and_4_by_hand_run_to_their_results(
    bench: RigUnderTest, procedure: str, name: str, script: list[dict[str, Any]]
) -> None:
    operator = ScriptedOperator(bench.control, script)
    operator.start()
    with rigclient.connect(name="pytest-bench-run") as rig:
        started = rig.start(PROCEDURES / procedure, **FAST)
        try:
            result: dict[str, Any] = dict(rig.wait(started["session"], timeout=120))
        except rigclient.RunFailed as failed:
            result = dict(failed.result)
    operator.join()
    bench.sim("fixture.table", seconds=0)
    assert result["outcome"] == "pass", result.get("reason")
    truth = bench.sim("truth")["ins"]["misalignment_deg"]
    found = result["methods"][name]["misalignment_deg"]
    observed = [k for k, axis in enumerate(AXES) if found.get(axis) is not None]
    assert observed, found  # method 3 standing observes yaw, method 4 pitch and yaw
    for k in observed:
        assert found[AXES[k]] == pytest.approx(truth[k], abs=0.02), (AXES[k], found, truth)
