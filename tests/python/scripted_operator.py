"""A scripted operator: answers rigd's prompts by acting on rig-sim with its hands, through the
Python client, as a technician following the study does (the end-to-end tests of the methods
by hand, and ``scripts/demo --by-hand``).

Each prompt gets the next action of the script, one per prompt in order:

    {"do": "as_asked", "hands": STUDY_HANDS, "error_deg": 4}      # what the prompt asks:
                                  # from its fixture and pose (and where rig-sim's INS is), a
                                  # place, a turn, the table or a confirm, as below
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
confirms with a note saying what it did. ``as_asked`` reads the prompt's ``fixture`` and
``pose`` (docs/api.md, Prompts): the INS not on that fixture yet is placed on it in that pose
(plus the fixture's offset in ``hands``: where its stop puts the housing, its tilt, azimuth and
re-seat); already on it, it is turned by the difference from the pose this operator last put it
in, overshooting by ``error_deg`` on the axis turned most (a turn by hand); a prompt without a
fixture while the INS is on one puts it back on the table (the one thing a plain prompt of a
procedure by hand asks then), and on the table is confirmed. It never reads the prompt's text.
``SCRIPTS`` holds the script of each shipped procedure by hand.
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

# The study's fixtures, as its technician handled them: the plate tilted, its stop at heading
# 5.44; the airframe's cradle tilted, at azimuth 30; the turns by hand 184 deg (error_deg 4).
STUDY_HANDS: dict[str, Action] = {
    "surface-plate": {"heading": 5.44, "tilt_roll": 0.01, "tilt_pitch": -0.02,
                      "reseat_sigma_deg": 0.0005},
    "airframe": {"tilt_roll": -0.01, "tilt_pitch": 0.015, "azimuth": 30, "reseat_sigma_deg": 0.001},
}  # fmt: skip
AS_ASKED: Action = {"do": "as_asked", "hands": STUDY_HANDS, "error_deg": 4}
# method 2 by hand spelled out: what AS_ASKED does at its two prompts.
PLATE: Action = {"do": "place", "fixture": "surface-plate", "heading": 5.44,
                 "tilt_roll": 0.01, "tilt_pitch": -0.02, "reseat_sigma_deg": 0.0005}  # fmt: skip
PLATE_TURN: Action = {"do": "turn", "heading": 184, "reseat_sigma_deg": 0.0005}
SCRIPTS: dict[str, list[Action]] = {
    "method2-surface-plate.yaml": [AS_ASKED] * 2,
    "method3-standing-reversal-by-hand.yaml": [AS_ASKED] * 2,
    "method4-airframe.yaml": [AS_ASKED] * 2,
    "full-calibration-by-hand.yaml": [AS_ASKED] * 5,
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
        self._posed: dict[str, dict[str, float]] = {}  # per fixture: the pose it last put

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
                    if action.get("do") == "as_asked":
                        action = self._as_asked(prompt, action)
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

    def _as_asked(self, prompt: Prompt, action: Action) -> Action:
        """The place, turn, table or confirm that does what the prompt asks."""
        fixture, pose = prompt.get("fixture"), prompt.get("pose")
        timing = {k: action[k] for k in ("seconds",) if k in action}
        on = sim_request(self.control, "fixture.state")["on"]
        if fixture is None or pose is None:
            return {"do": "table", **timing} if on != "table" else {"do": "confirm"}
        hands = dict(action.get("hands", {}).get(fixture, {}))
        asked = {"roll": float(pose["roll"]), "pitch": float(pose["pitch"]),
                 "heading": float(pose["heading"])}  # fmt: skip
        last = self._posed.get(fixture)
        self._posed[fixture] = asked
        if on != fixture or last is None:
            place: Action = {"do": "place", "fixture": fixture, **timing}
            for k in ("tilt_roll", "tilt_pitch", "azimuth", "reseat_sigma_deg"):
                if k in hands:
                    place[k] = hands[k]
            for axis, value in asked.items():
                place[axis] = value + float(hands.get(axis, 0))
            return place
        turn = {axis: asked[axis] - last[axis] for axis in asked}
        most = max(turn, key=lambda axis: abs(turn[axis]))
        if turn[most] == 0:
            return {"do": "confirm"}
        error = float(action.get("error_deg", 0))
        turn[most] += error if turn[most] > 0 else -error
        out: Action = {"do": "turn", **{k: v for k, v in turn.items() if v != 0}, **timing}
        if "reseat_sigma_deg" in hands:
            out["reseat_sigma_deg"] = hands["reseat_sigma_deg"]
        return out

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
