"""An example production test, as a lab writes it with pytest and rigclient.

A unit that left calibration is checked before it ships: power it, check it booted and who it
is, run the verification procedure (nothing is written to the INS) and assert that every
residual is inside its tolerance with margin to spare. In the lab:

    RIGD_SOCKET=/run/rig/rigd.sock /usr/bin/python3 -m pytest python/examples/test_production.py \
        # RIG_PROCEDURES=/opt/rig/procedures: where verify-only.yaml is (default: this checkout's)

ctest runs this same file against rig-sim (tests/python/rig_under_test.py).
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Iterator, Literal

import pytest

import rigclient
from rigclient.types import RunResult

#: A production unit must pass with half the procedure's tolerance left unused.
MARGIN = 0.5
AXES: tuple[Literal["roll", "pitch", "yaw"], ...] = ("roll", "pitch", "yaw")
PROCEDURES = Path(
    os.environ.get("RIG_PROCEDURES", Path(__file__).resolve().parents[2] / "procedures")
)


@pytest.fixture
def rig() -> Iterator[rigclient.Rig]:
    with rigclient.connect(name="production-test") as rig:
        yield rig


def test_unit_passes_verification(rig: rigclient.Rig) -> None:
    boots = rig.status()["ins"]["counters"]["boot_ups"]
    rig.power(True)
    deadline = time.monotonic() + 30
    while True:  # powered and booted: the INS announced a boot-up since we switched it on
        status = rig.status()
        if status["power"]["power_good"] and status["ins"]["counters"]["boot_ups"] > boots:
            break
        assert time.monotonic() < deadline, f"the INS did not boot: {status}"
        time.sleep(0.2)
    serial = rig.ins_parameters()["identity"]["serial"]

    try:
        result: RunResult = rig.run(PROCEDURES / "verify-only.yaml", capture_s=1)
    except rigclient.RunFailed as failed:
        pytest.fail(f"INS {serial}: {failed} (report: {failed.result.get('path', failed.session)})")

    verify = result["verify"]
    assert verify is not None and verify["pass"], result.get("reason")
    assert [c["name"] for c in verify["checks"]] == ["level_h90", "roll180"]
    for check in verify["checks"]:
        assert check["compensated"], f"{check['name']}: the INS was not compensating"
        for axis in AXES:
            residual = check["residual_deg"][axis]
            tolerance = check["tolerance_deg"][axis]
            assert residual is not None and tolerance is not None
            assert abs(residual) <= MARGIN * tolerance, (
                f"INS {serial} {check['name']}: {axis} residual {residual:+.4f} deg uses more "
                f"than {MARGIN:.0%} of its tolerance {tolerance} deg"
            )
    assert rig.status()["power"]["on"] is False  # the procedure's teardown powered it off
