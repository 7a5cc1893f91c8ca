"""The full calibration as the study did it, end to end on rig-sim: method 1 on the table, the
scripted operator puts the INS on the surface plate (method 2) and in the airframe (method 4)
and back on the table, as each prompt's fixture and pose ask, rigd uploads the best result,
re-powers and verifies; and method 3 by hand, the operator acting on its prompts alike. Run
by ctest as ``e2e.full_by_hand`` (labels e2e, slow):

    PYTHONPATH=python:tests/python /usr/bin/python3 -m pytest -p rig_under_test \
        tests/python/e2e_full_by_hand.py
"""

from __future__ import annotations

from typing import Any, Iterator

import pytest

import rigclient
from rig_under_test import SOURCE_DIR, RigUnderTest
from scripted_operator import SCRIPTS, ScriptedOperator

PROCEDURE = "full-calibration-by-hand.yaml"
AXES = ("roll", "pitch", "yaw")


@pytest.fixture(autouse=True)
def ins_back_on_the_table(rig_under_test: RigUnderTest) -> Iterator[None]:
    yield
    rig_under_test.sim("fixture.table", seconds=0)


def test_methods_1_2_and_4_by_hand_upload_the_best_and_verify(
    rig_under_test: RigUnderTest,
) -> None:
    script = [{**a, "seconds": 1} for a in SCRIPTS[PROCEDURE]]
    operator = ScriptedOperator(rig_under_test.control, script)
    operator.start()
    with rigclient.connect(name="pytest-run") as rig:
        started = rig.start(SOURCE_DIR / "procedures" / PROCEDURE, capture_s=1)
        try:
            result: dict[str, Any] = dict(rig.wait(started["session"], timeout=300))
        except rigclient.RunFailed as failed:
            result = dict(failed.result)
    operator.join()
    assert result["outcome"] == "pass", result.get("reason")
    # The operator did what each prompt's fixture and pose asked: on the plate, turned 184 deg
    # about the vertical, into the airframe, rolled 184 deg, back on the table.
    done = [(a["do"], a.get("fixture"), a.get("heading"), a.get("roll")) for _, a in
            operator.answered]  # fmt: skip
    assert done == [("place", "surface-plate", 5.44, 0), ("turn", None, 184, None),
                    ("place", "airframe", 0, 0), ("turn", None, None, 184),
                    ("table", None, None, None)], done  # fmt: skip
    assert [p["fixture"] for p, _ in operator.answered] == [
        "surface-plate", "surface-plate", "airframe", "airframe", None]
    assert [p["answer"] for p in result["prompts"]] == ["confirm"] * 5

    # Each method from its own place: the table, the plate, the airframe.
    methods = result["methods"]
    assert set(methods) == {"m1", "m2", "m4"}
    assert methods["m2"]["details"]["fixture"]["name"] == "surface-plate"
    assert methods["m4"]["details"]["fixture"]["name"] == "airframe"
    on = {c["name"]: c.get("fixture") for c in result["captures"]}
    assert on["roll180"] is None and on["verify_roll180"] is None
    assert on["h0"] == on["h180"] == "surface-plate"
    assert on["roll0"] == on["roll180_airframe"] == "airframe"

    # Every estimate within its reported 2 sigma of the simulator's truth, on the axes it observes.
    truth = dict(zip(AXES, rig_under_test.sim("truth")["ins"]["misalignment_deg"]))
    observed = {"m1": AXES, "m2": ("roll", "pitch"), "m4": ("pitch", "yaw")}
    for name, axes in observed.items():
        value, sigma = methods[name]["misalignment_deg"], methods[name]["uncertainty_deg"]
        for axis in AXES:
            if axis not in axes:
                assert value.get(axis) is None, (name, axis)
                continue
            error = value[axis] - truth[axis]
            assert abs(error) <= 2 * sigma[axis], (name, axis, error, sigma[axis])

    # The best (method 1, the only one with all three axes) agrees with the others, is uploaded
    # and verified after the re-power, back on the table.
    assert result["best"]["chosen"] == "m1", result["best"]
    assert all(c["agree"] for c in result["comparison_deg"]), result["comparison_deg"]
    assert len(result["comparison_deg"]) == 3
    assert result["final"] == "m1"
    assert result["upload"]["from"] == "m1" and result["upload"]["pass"], result["upload"]
    assert result["upload"]["active"]["enabled"], result["upload"]["active"]
    checks = result["verify"]["checks"]
    assert [c["name"] for c in checks] == ["roll180", "level_h90"]
    assert all(c["pass"] for c in checks), checks
    assert rig_under_test.sim("fixture.state")["on"] == "table"
    assert rig_under_test.sim("state")["relay"]["coil"] is False  # teardown powered it off


def test_method_3_by_hand_as_its_prompts_ask(rig_under_test: RigUnderTest) -> None:
    name = "method3-standing-reversal-by-hand.yaml"
    script = [{**a, "seconds": 1} for a in SCRIPTS[name]]
    operator = ScriptedOperator(rig_under_test.control, script)
    operator.start()
    with rigclient.connect(name="pytest-run") as rig:
        started = rig.start(SOURCE_DIR / "procedures" / name, capture_s=1)
        result: dict[str, Any] = dict(rig.wait(started["session"], timeout=120))
    operator.join()
    assert result["outcome"] == "pass", result.get("reason")
    assert [(a["do"], a.get("pitch"), a.get("heading")) for _, a in operator.answered] == [
        ("place", 90, 5.44), ("turn", None, 184)]
    truth = dict(zip(AXES, rig_under_test.sim("truth")["ins"]["misalignment_deg"]))
    m3 = result["methods"]["m3"]
    for axis, value in m3["misalignment_deg"].items():
        if value is not None:
            assert abs(value - truth[axis]) <= 2 * m3["uncertainty_deg"][axis], (axis, value)
