"""A pytest plugin: a real rig-sim and rigd for the Python client's tests and the example
production test, started once per test session, as tests/e2e and scripts/demo start them.

    PYTHONPATH=python:tests/python /usr/bin/python3 -m pytest -p rig_under_test \
        tests/python python/examples

(ctest runs exactly that; RIG_SIM_BIN, RIGD_BIN and RIG_SOURCE_DIR name the binaries and the
checkout, defaulting to build/bin of this checkout.) rig-sim gets free ports and a temporary
state directory; rigd gets the simulator's rigd configuration with those ports, a temporary
socket and sessions directory. ``RIGD_SOCKET`` is set for the whole session, so a script calls
``rigclient.connect()`` as it would in the lab. Before the tests, the simulated INS is given its
true misalignment through one upload (a procedure of one ``upload`` step), so it is
compensated as a unit that left calibration is and ``procedures/verify-only.yaml`` can pass.
RIG_KEEP=1 keeps the temporary directory (logs, sessions) for a look afterwards.
``RigUnderTest(table=False)`` is a bench without a table: rigd's configuration says
``table: none`` (rig-sim still serves its table; rigd does not connect to it).
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any, Iterator

import pytest

import rigclient
from scripted_operator import sim_request

SOURCE_DIR = Path(os.environ.get("RIG_SOURCE_DIR", Path(__file__).resolve().parents[2]))
BIN_DIR = SOURCE_DIR / "build" / "bin"
RIG_SIM_BIN = Path(os.environ.get("RIG_SIM_BIN", BIN_DIR / "rig-sim"))
RIGD_BIN = Path(os.environ.get("RIGD_BIN", BIN_DIR / "rigd"))


def _wait_for(what: str, seconds: float, check: Any, log: Path | None = None) -> Any:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        value = check()
        if value:
            return value
        time.sleep(0.05)  # polling a child's start-up, bounded by the deadline
    tail = log.read_text(errors="replace")[-3000:] if log and log.exists() else ""
    raise RuntimeError(f"{what} within {seconds:g} s; its log:\n{tail}")


class RigUnderTest:
    """rig-sim and rigd as child processes in one temporary directory."""

    def __init__(self, *, table: bool = True) -> None:
        self.table = table
        self.dir = Path(tempfile.mkdtemp(prefix="rig-python."))
        self.socket = self.dir / "rigd.sock"
        self.sessions = self.dir / "sessions"
        self.procedures = self.dir / "procedures"  # rigd's first procedure directory
        self.control = ""
        self._sim: subprocess.Popen[bytes] | None = None
        self._rigd: subprocess.Popen[bytes] | None = None

    def start(self) -> None:
        for binary in (RIG_SIM_BIN, RIGD_BIN):
            if not binary.exists():
                raise RuntimeError(f"{binary} not found: build it (cmake --build build)")
        sim_out = self.dir / "rig-sim.out"
        with open(sim_out, "wb") as out, open(self.dir / "rig-sim.log", "wb") as log:
            self._sim = subprocess.Popen(
                [str(RIG_SIM_BIN), "--config", str(SOURCE_DIR / "config/sim.yaml"),
                 "--modbus-port", "0", "--can-port", "0", "--state-dir", str(self.dir / "sim")],
                stdout=out, stderr=log)  # fmt: skip

        def ready_line() -> str | None:
            for line in sim_out.read_text(errors="replace").splitlines():
                if line.startswith("rig-sim ready"):
                    return line
            return None

        ready = _wait_for("rig-sim printed no ready line", 30, ready_line, self.dir / "rig-sim.log")
        m = re.search(r"modbus=[^ ]*:([0-9]+) can=[^ ]*:([0-9]+) .*control=([^ ]+)", ready)
        if not m:
            raise RuntimeError(f"cannot read rig-sim's ready line: {ready}")
        self.control = m.group(3)
        config = (SOURCE_DIR / "config/rig-sim.yaml").read_text()
        config = config.replace("port: 1502", f"port: {m.group(1)}")
        config = config.replace("port: 29536", f"port: {m.group(2)}")
        config = config.replace("profile: tables/", f"profile: {SOURCE_DIR}/config/tables/")
        if not self.table:  # the table's section becomes table: none (the limits may stay)
            config = re.sub(r"(?ms)^table:\n.*?^(?=relay:)", "table: none\n", config)
        self.procedures.mkdir(exist_ok=True)
        config += f"procedure_dirs: [{self.procedures}, {SOURCE_DIR}/procedures]\n"
        (self.dir / "rig.yaml").write_text(config)
        with open(self.dir / "rigd.log", "wb") as log:
            self._rigd = subprocess.Popen(
                [str(RIGD_BIN), "--config", str(self.dir / "rig.yaml"),
                 "--socket", str(self.socket), "--sessions", str(self.sessions)],
                stdout=log, stderr=subprocess.STDOUT)  # fmt: skip

        def table_ready() -> bool:
            if self._rigd is not None and self._rigd.poll() is not None:
                log = (self.dir / "rigd.log").read_text(errors="replace")
                raise RuntimeError("rigd exited; its log:\n" + log[-3000:])
            try:
                with rigclient.connect(self.socket, name="rig-under-test", timeout=2) as rig:
                    table = rig.status()["table"]
                    return table["connected"] or (not self.table and table.get("state") == "none")
            except (rigclient.RigConnectionError, TimeoutError):
                return False

        what = "rigd did not connect the table" if self.table else "rigd did not start"
        _wait_for(what, 30, table_ready, self.dir / "rigd.log")

    def sim(self, cmd: str, **args: Any) -> Any:
        """A request to the simulator's control socket (docs/rig-sim.md): its ``result``."""
        return sim_request(self.control, cmd, **args)

    def compensate_ins(self) -> None:
        """Stores the simulated INS's true misalignment in it, through the one upload."""
        roll, pitch, yaw = self.sim("truth")["ins"]["misalignment_deg"]
        procedure = self.procedures / "compensate.yaml"
        procedure.write_text(
            "name: compensate-sim-ins\n"
            "description: test set-up, the simulated INS gets its true misalignment\n"
            "setup:\n  - power: {on: true}\n  - wait_ins: {until: booted, timeout_s: 30}\n"
            "main:\n  - upload:\n      from: simulator truth\n"
            f"      set: {{roll: {roll:.6f}, pitch: {pitch:.6f}, yaw: {yaw:.6f}, enabled: true}}\n"
            "teardown:\n  - power: {on: false}\n")  # fmt: skip
        with rigclient.connect(self.socket, name="rig-under-test") as rig:
            rig.run(procedure, timeout=120)

    def stop(self) -> None:
        for process in (self._rigd, self._sim):
            if process is not None and process.poll() is None:
                process.terminate()
                try:
                    process.wait(20)
                except subprocess.TimeoutExpired:
                    process.kill()
                    process.wait()
        if not os.environ.get("RIG_KEEP"):
            shutil.rmtree(self.dir, ignore_errors=True)


@contextlib.contextmanager
def running(rig: RigUnderTest, *, compensate: bool = True) -> Iterator[RigUnderTest]:
    """Starts `rig` (its INS compensated unless told not to); RIGD_SOCKET points at its rigd
    until the end, when both are stopped."""
    previous = os.environ.get("RIGD_SOCKET")
    try:
        rig.start()
        if compensate:
            rig.compensate_ins()
        os.environ["RIGD_SOCKET"] = str(rig.socket)
        yield rig
    finally:
        if previous is None:
            os.environ.pop("RIGD_SOCKET", None)
        else:
            os.environ["RIGD_SOCKET"] = previous
        rig.stop()


@pytest.fixture(scope="session", autouse=True)
def rig_under_test() -> Iterator[RigUnderTest]:
    """The running rig-sim + rigd; RIGD_SOCKET points at this rigd for the whole session."""
    with running(RigUnderTest()) as rig:
        yield rig
