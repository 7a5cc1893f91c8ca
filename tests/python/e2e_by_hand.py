"""Methods 2-4 by hand, end to end: rigd prompts, the scripted operator acts on rig-sim's hands
and answers, rigd checks the turn from the INS's attitude. Run by ctest as ``e2e.by_hand``
(label e2e), not by the rigclient suite (its name does not start with test_):

    PYTHONPATH=python:tests/python /usr/bin/python3 -m pytest -p rig_under_test \
        tests/python/e2e_by_hand.py
"""

from __future__ import annotations

from typing import Any, Iterator

import pytest

import rigclient
from rig_under_test import SOURCE_DIR, RigUnderTest
from scripted_operator import PLATE, PLATE_TURN, ScriptedOperator

PROCEDURES = SOURCE_DIR / "procedures"
FAST: dict[str, float] = {"capture_s": 0.5}
# The study's plate: heading 5.44 before the turn, -178.56 after it: a turn of 184 deg.
PLACE: dict[str, Any] = {**PLATE, "seconds": 1}
TURN_184: dict[str, Any] = {**PLATE_TURN, "seconds": 1}


@pytest.fixture(autouse=True)
def ins_back_on_the_table(rig_under_test: RigUnderTest) -> Iterator[None]:
    yield
    rig_under_test.sim("fixture.table", seconds=0)


def run_by_hand(
    rig_under_test: RigUnderTest, procedure: str, script: list[dict[str, Any]], **params: Any
) -> tuple[rigclient.Rig, dict[str, Any], ScriptedOperator]:
    operator = ScriptedOperator(rig_under_test.control, script)
    operator.start()
    rig = rigclient.connect(name="pytest-run")
    started = rig.start(PROCEDURES / procedure, **{**FAST, **params})
    try:
        result: dict[str, Any] = dict(rig.wait(started["session"], timeout=120))
    except rigclient.RunFailed as failed:
        result = dict(failed.result)
    operator.join()
    return rig, result, operator


def step(result: dict[str, Any], name: str) -> dict[str, Any]:
    found = [s for s in result["steps"] if s["name"] == name]
    assert found, [s["name"] for s in result["steps"]]
    return dict(found[0])


def measurement(s: dict[str, Any], name: str) -> dict[str, Any]:
    found = [m for m in s["measurements"] if m["name"] == name]
    assert found, s
    return dict(found[0])


def test_a_184_deg_turn_on_the_plate_measures_roll_and_pitch(
    rig_under_test: RigUnderTest,
) -> None:
    rig, result, operator = run_by_hand(rig_under_test, "method2-surface-plate.yaml",
                                        [PLACE, TURN_184])  # fmt: skip
    rig.close()
    assert result["outcome"] == "pass", result.get("reason")
    assert [a for _, a in operator.answered] == [PLACE, TURN_184]
    assert [p["answer"] for p in result["prompts"]] == ["confirm", "confirm"]
    turned = measurement(step(result, "prompt surface-plate roll 0 pitch 0 heading 180 (station "
                                      "h180)"), "turned_deg")  # fmt: skip
    assert turned["value"] == pytest.approx(176, abs=0.1)  # 184 deg is 176 the short way
    truth = rig_under_test.sim("truth")["ins"]["misalignment_deg"]
    m2 = result["methods"]["m2"]
    assert m2["misalignment_deg"]["roll"] == pytest.approx(truth[0], abs=0.02)
    assert m2["misalignment_deg"]["pitch"] == pytest.approx(truth[1], abs=0.02)
    assert m2["details"]["fixture"]["name"] == "surface-plate"
    for name in ("h0", "h180"):
        assert [c for c in result["captures"] if c["name"] == name][0]["fixture"] == "surface-plate"


def test_a_turn_forgotten_is_caught_and_prompted_again(rig_under_test: RigUnderTest) -> None:
    turn = {"do": "turn", "heading": 180, "seconds": 1}
    rig, result, operator = run_by_hand(rig_under_test, "method2-surface-plate.yaml",
                                        [PLACE, {"do": "confirm"}, turn])  # fmt: skip
    rig.close()
    assert result["outcome"] == "pass", result.get("reason")
    prompts = [p for p, _ in operator.answered]
    assert len(prompts) == 3 and len(result["prompts"]) == 3
    assert prompts[2]["text"].startswith("the INS turned 0.0 deg, not about 180: turn it and "
                                         "confirm again. Turn the INS 180 deg")  # fmt: skip
    assert prompts[1]["step"] == prompts[2]["step"]


def test_a_prompt_not_answered_ends_the_run_as_an_error_naming_the_step(
    rig_under_test: RigUnderTest,
) -> None:
    rig, result, _ = run_by_hand(rig_under_test, "method2-surface-plate.yaml",
                                 [PLACE, {"do": "ignore"}], prompt_timeout_s=2)  # fmt: skip
    rig.close()
    assert result["outcome"] == "error"
    assert "station h180" in result["reason"] and "was not answered within 2 s" in result[
        "reason"]  # fmt: skip
    assert rig_under_test.sim("state")["relay"]["coil"] is False  # teardown powered it off


def test_an_abort_during_a_prompt_ends_the_run_safely(rig_under_test: RigUnderTest) -> None:
    rig, result, _ = run_by_hand(rig_under_test, "method4-airframe.yaml",
                                 [{"do": "place", "fixture": "airframe", "seconds": 1},
                                  {"do": "stop"}])  # fmt: skip
    rig.close()
    assert result["outcome"] == "aborted"
    assert [s["outcome"] for s in result["steps"] if s["name"] == "power off"] == ["pass"]
    assert rig_under_test.sim("state")["relay"]["coil"] is False
