"""A scripted operator: answers rigd's prompts by acting on rig-sim with its hands, through the
Python client, as a technician following the study does (the end-to-end tests of the methods
by hand, and ``scripts/demo --by-hand``).

Each prompt gets the next action of the script, one per prompt in order:

    {"do": "place", "fixture": "surface-plate", "heading": 5.44}   # fixture.place, then confirm
    {"do": "turn", "heading": 184, "reseat_sigma_deg": 0.0005}     # fixture.turn, then confirm
    {"do": "table"}               # fixture.table (the INS back on the table), then confirm
    {"do": "confirm"}             # confirms without touching the INS (a turn forgotten)
    {"do": "abort", "note": ...}  # answers abort
    {"do": "stop"}                # aborts the run (procedure.abort) while the prompt is open
    {"do": "ignore"}              # never answers: the prompt times out

    operator = ScriptedOperator(control, [place, turn])     # rig-sim's control socket
    operator.start()                                        # a thread; rigd's socket from
    result = rig.run("procedures/method2-surface-plate.yaml")   # RIGD_SOCKET
    operator.join()
    operator.answered   # [(prompt, action), ...]

A place, turn or table waits until rig-sim says the hands let go (``fixture.state``), then
confirms with a note saying what it did. ``SCRIPTS`` holds the script that does what each
shipped procedure by hand asks, in its prompts' order.
"""

from __future__ import annotations

import json
import socket
import threading
import time
from pathlib import Path
from typing import Any

import rigclient
from rigclient.types import Prompt

Action = dict[str, Any]

_PLACE_KEYS = ("fixture", "roll", "pitch", "heading", "tilt_roll", "tilt_pitch", "azimuth",
               "reseat_sigma_deg", "seconds")  # fmt: skip
_TURN_KEYS = ("roll", "pitch", "heading", "reseat_sigma_deg", "seconds")
_KEYS = {"place": _PLACE_KEYS, "turn": _TURN_KEYS, "table": ("seconds",)}

# What each shipped procedure by hand asks, prompt by prompt, done as the study's technician did
# it: the plate (tilted, its stop at heading 5.44) turned 184 deg, the airframe rolled 184 deg.
PLATE: Action = {"do": "place", "fixture": "surface-plate", "heading": 5.44,
                 "tilt_roll": 0.01, "tilt_pitch": -0.02, "reseat_sigma_deg": 0.0005}  # fmt: skip
PLATE_TURN: Action = {"do": "turn", "heading": 184, "reseat_sigma_deg": 0.0005}
AIRFRAME: Action = {"do": "place", "fixture": "airframe", "tilt_roll": -0.01,
                    "tilt_pitch": 0.015, "azimuth": 30, "reseat_sigma_deg": 0.001}  # fmt: skip
AIRFRAME_ROLL: Action = {"do": "turn", "roll": 184, "reseat_sigma_deg": 0.001}
TABLE: Action = {"do": "table"}
SCRIPTS: dict[str, list[Action]] = {
    "method2-surface-plate.yaml": [PLATE, PLATE_TURN],
    "method4-airframe.yaml": [AIRFRAME, AIRFRAME_ROLL],
    "full-calibration-by-hand.yaml": [PLATE, PLATE_TURN, AIRFRAME, AIRFRAME_ROLL, TABLE],
}


def sim_request(control: str | Path, cmd: str, **args: Any) -> Any:
    """One request to rig-sim's control socket (docs/rig-sim.md): its ``result``."""
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
        s.settimeout(5)
        s.connect(str(control))
        s.sendall(json.dumps({"id": 1, "cmd": cmd, **args}).encode() + b"\n")
        reply = b""
        while not reply.endswith(b"\n"):
            chunk = s.recv(65536)
            if not chunk:
                break
            reply += chunk
    answer = json.loads(reply)
    if not answer.get("ok"):
        raise RuntimeError(f"rig-sim refused {cmd}: {answer.get('error')}")
    return answer["result"]


class ScriptedOperator:
    """Answers the prompts of one run, one action each, on its own thread."""

    def __init__(
        self,
        control: str | Path,
        script: list[Action],
        *,
        socket_path: str | Path | None = None,
        name: str = "scripted-operator",
        prompt_timeout: float = 120,
    ) -> None:
        self.control = control
        self.script = list(script)
        self.socket_path = socket_path
        self.name = name
        self.prompt_timeout = prompt_timeout
        self.answered: list[tuple[Prompt, Action]] = []
        self.error: BaseException | None = None
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name=self.name, daemon=True)
        self._thread.start()

    def join(self, timeout: float = 60) -> None:
        """Waits for the script's end; raises what went wrong on the operator's side."""
        if self._thread is not None:
            self._thread.join(timeout)
            if self._thread.is_alive():
                raise TimeoutError(f"{self.name}: still at its script after {timeout:g} s")
        if self.error is not None:
            raise self.error

    def _run(self) -> None:
        try:
            with rigclient.connect(self.socket_path, name=self.name) as rig:
                for action in self.script:
                    prompt = rig.wait_prompt(timeout=self.prompt_timeout)
                    self.answered.append((prompt, action))
                    if not self._act(rig, prompt, action):
                        return
                    self._wait_closed(rig, prompt)
        except BaseException as e:  # handed to join(), on the test's thread
            self.error = e

    def _act(self, rig: rigclient.Rig, prompt: Prompt, action: Action) -> bool:
        """Does the action; False when the script ends here (the prompt is left open)."""
        do = action.get("do")
        if do == "ignore":
            return False
        if do == "stop":
            rig.abort()
            return False
        if do == "abort":
            rig.answer(prompt["prompt_id"], "abort", note=action.get("note"))
            return False
        note = "confirmed without touching it"
        if do in _KEYS:
            args = {k: action[k] for k in _KEYS[do] if k in action}
            sim_request(self.control, f"fixture.{do}", **args)
            self._wait_still(float(action.get("seconds", 2)) + 10)
            note = f"fixture.{do} " + json.dumps(args, sort_keys=True)
        elif do != "confirm":
            raise ValueError(f"{self.name}: unknown action {action!r}")
        rig.answer(prompt["prompt_id"], note=note)
        return True

    def _wait_still(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while sim_request(self.control, "fixture.state")["moving"]:
            if time.monotonic() > deadline:
                raise TimeoutError(f"{self.name}: rig-sim's hands still moving after {seconds:g} s")
            time.sleep(0.05)  # polling the simulator, bounded by the deadline

    def _wait_closed(self, rig: rigclient.Rig, prompt: Prompt) -> None:
        """Until the answered prompt is no longer the open one (rigd went on)."""
        deadline = time.monotonic() + 10
        while (now := rig.prompt()) is not None and now["prompt_id"] == prompt["prompt_id"]:
            if time.monotonic() > deadline:
                raise TimeoutError(f"{self.name}: prompt {prompt['prompt_id']} still open")
            time.sleep(0.05)  # polling rigd, bounded by the deadline
