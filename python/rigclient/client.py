"""The connection to rigd: one Unix socket, JSON-RPC 2.0, one JSON object per line.

A :class:`Rig` is one client of rigd, as ``rigctl`` is: the first motion call makes it the owner
of motion until it calls :meth:`Rig.release` or disconnects. It is not thread-safe: use it from
one thread (open a second connection for a second thread). Notifications that arrive while a
call waits for its answer are kept for the :class:`Subscription` that reads them.

Worked example (the INS powered, a move, a procedure run, a stream)::

    import rigclient

    with rigclient.connect(name="bench-3") as rig:      # $RIGD_SOCKET or /run/rig/rigd.sock
        print(rig.status()["table"]["axes"])
        rig.enable(True)                                 # drives are never switched on by a move
        moved = rig.move(pose={"roll": 180, "pitch": 0, "heading": 0})
        print(moved["position"])                         # {'inner': 180.0, 'middle': 0.0, ...}
        result = rig.run("procedures/verify-only.yaml", capture_s=2)
        for check in result["verify"]["checks"]:
            print(check["name"], check["residual_deg"])
        with rig.subscribe("attitude", timeout=5) as samples:
            for n in samples:
                print(n.params["roll"])
                break
"""

from __future__ import annotations

import json
import os
import socket
import time
from collections import deque
from dataclasses import dataclass
from types import TracebackType
from typing import Any, Iterator, Literal, Mapping, cast

from .errors import RigConnectionError, RunFailed, error_from
from .types import (
    Answered,
    AxesTarget,
    Capture,
    InsParameters,
    MethodInfo,
    MoveResult,
    ParamValue,
    Plan,
    Pose,
    ProcedureStatus,
    Prompt,
    RunResult,
    SessionEntry,
    SessionPage,
    Started,
    Status,
    Validated,
)

#: rigd's socket when neither an argument nor ``RIGD_SOCKET`` names one.
DEFAULT_SOCKET = "/run/rig/rigd.sock"

#: How many notifications a subscription keeps while it is not being read; beyond that the oldest
#: are dropped (counted in :attr:`Rig.dropped`), as rigd does for a slow client.
PENDING_PER_SUBSCRIPTION = 10_000

_MAX_LINE = 64 * 1024 * 1024


def default_socket() -> str:
    """``$RIGD_SOCKET`` if set and not empty, else ``/run/rig/rigd.sock``."""
    return os.environ.get("RIGD_SOCKET") or DEFAULT_SOCKET


def connect(
    socket_path: str | os.PathLike[str] | None = None,
    *,
    name: str = "python",
    timeout: float = 30.0,
) -> Rig:
    """Connects to rigd and introduces this client by ``name`` (shown to other clients when this
    one owns motion). ``socket_path`` defaults to :func:`default_socket`. ``timeout`` is the
    default wait for an answer, in seconds; methods that wait for the rig (a move, a capture, a
    run) wait as long as the rig needs."""
    return Rig(socket_path, name=name, timeout=timeout)


@dataclass(frozen=True)
class Notification:
    """A message rigd sent on its own: ``stream`` is ``attitude``, ``table``, ``events``,
    ``progress``, or ``dropped`` (``{"dropped": N}``: rigd dropped N notifications because this
    client read too slowly); ``params`` its content (see rigclient.types: AttitudeSample,
    TableUpdate, Event, Progress)."""

    stream: str
    params: dict[str, Any]


class Rig:
    """One connection to rigd. Prefer :func:`connect`; use as a context manager to close it."""

    def __init__(
        self,
        socket_path: str | os.PathLike[str] | None = None,
        *,
        name: str = "python",
        timeout: float = 30.0,
    ):
        self.socket_path = os.fspath(socket_path) if socket_path is not None else default_socket()
        self.timeout = timeout
        #: Notifications this client dropped because nobody read them (PENDING_PER_SUBSCRIPTION).
        self.dropped = 0
        self._next_id = 1
        self._buffer = bytearray()
        self._subscriptions: list[Subscription] = []
        self._sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            self._sock.settimeout(timeout)
            self._sock.connect(self.socket_path)
        except OSError as e:
            self._sock.close()
            raise RigConnectionError(
                f"cannot connect to rigd at {self.socket_path}: {e.strerror or e}; is rigd "
                "running? (give the socket as an argument or in RIGD_SOCKET)"
            ) from e
        try:
            self.client_id: int = int(self.call("hello", {"name": name})["client"])
        except BaseException:
            self.close()
            raise

    # --- the connection ---------------------------------------------------------------------

    def __enter__(self) -> Rig:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def close(self) -> None:
        """Closes the connection; rigd releases motion if this client owned it."""
        self._sock.close()

    def call(
        self, method: str, params: Mapping[str, Any] | None = None, *, timeout: float | None = None
    ) -> Any:
        """Calls any method (docs/api.md) and returns its ``result``. Raises the
        :class:`~rigclient.RigError` subclass of the error's code, ``TimeoutError`` when no answer
        came within ``timeout`` (default: the connection's), :class:`~rigclient.RigConnectionError`
        when the connection is lost."""
        request_id = self._next_id
        self._next_id += 1
        request = {"jsonrpc": "2.0", "id": request_id, "method": method}
        request["params"] = dict(params or {})
        try:
            line = json.dumps(request, allow_nan=False).encode("utf-8") + b"\n"  # NaN: ValueError
            self._sock.sendall(line)
        except OSError as e:
            self._raise_refusal()  # rigd may have said why it closed the connection
            raise RigConnectionError(
                f"{method}: cannot send to rigd at {self.socket_path}: {e}"
            ) from e
        wait = self.timeout if timeout is None else timeout
        deadline = time.monotonic() + wait
        while True:
            message = self._read_message(deadline, f"the answer to {method} within {wait:g} s")
            if "id" not in message:
                self._keep(message)
                continue
            if message["id"] is not None and message["id"] != request_id:
                continue  # the late answer of a call that timed out
            if "error" in message:
                raise error_from(message["error"], method if message["id"] is not None else None)
            return message.get("result")

    def _raise_refusal(self) -> None:
        try:
            while True:
                message = self._read_message(time.monotonic() + 1.0, "the reason")
                if message.get("id", 0) is None and "error" in message:
                    raise error_from(message["error"])
        except (OSError, TimeoutError):
            return

    # --- streams ----------------------------------------------------------------------------

    def subscribe(self, *streams: str, timeout: float | None = None) -> Subscription:
        """Subscribes to streams (``attitude``, ``table``, ``events``, ``progress``) and returns
        an iterator of their :class:`Notification` s from now on, oldest first. Iterating waits
        for the next one; with ``timeout`` (seconds) a wait longer than that raises
        ``TimeoutError``. Each subscription of a connection sees every notification of its
        streams. Closing it (or leaving its ``with`` block) unsubscribes the streams no other
        open subscription of this connection reads."""
        if not streams:
            raise ValueError("subscribe: name a stream (attitude, table, events, progress)")
        subscription = Subscription(self, streams, timeout)
        self._subscriptions.append(subscription)  # before the answer: notifications may precede it
        try:
            self.call("subscribe", {"streams": list(streams)})
        except BaseException:
            self._subscriptions.remove(subscription)
            raise
        return subscription

    def _unsubscribe(self, subscription: Subscription) -> None:
        self._subscriptions.remove(subscription)
        still_read = {s for other in self._subscriptions for s in other.streams}
        last = [s for s in dict.fromkeys(subscription.streams) if s not in still_read]
        if last and self._sock.fileno() >= 0:
            self.call("unsubscribe", {"streams": last})

    def _next_notification(
        self, subscription: Subscription, deadline: float | None
    ) -> Notification:
        while not subscription._queue:
            what = "notification on " + ", ".join(subscription.streams)
            message = self._read_message(deadline, what)
            if "id" in message:
                if message["id"] is None and "error" in message:
                    raise error_from(message["error"])
                continue  # the late answer of a call that timed out
            self._keep(message)
        return subscription._queue.popleft()

    def _keep(self, message: dict[str, Any]) -> None:
        stream = message.get("method")
        params = message.get("params")
        if not isinstance(stream, str):
            return
        notification = Notification(stream, params if isinstance(params, dict) else {})
        for subscription in self._subscriptions:
            if stream in subscription.streams or stream == "dropped":
                if len(subscription._queue) >= PENDING_PER_SUBSCRIPTION:
                    subscription._queue.popleft()
                    self.dropped += 1
                subscription._queue.append(notification)

    def _read_message(self, deadline: float | None, waiting_for: str) -> dict[str, Any]:
        while True:
            end = self._buffer.find(b"\n")
            if end >= 0:
                line = bytes(self._buffer[:end])
                del self._buffer[: end + 1]
                if not line.strip():
                    continue
                try:
                    message = json.loads(line)
                except ValueError as e:
                    raise RigConnectionError(
                        f"rigd sent a line that is not JSON ({e}): {line[:200]!r}"
                    ) from e
                if not isinstance(message, dict):
                    raise RigConnectionError(
                        f"rigd sent a line that is not a JSON object: {line[:200]!r}"
                    )
                return message
            if len(self._buffer) > _MAX_LINE:
                raise RigConnectionError(f"rigd sent a line longer than {_MAX_LINE} bytes")
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                raise TimeoutError(f"rigd at {self.socket_path}: no {waiting_for}")
            try:
                self._sock.settimeout(left)
                chunk = self._sock.recv(65536)
            except socket.timeout:
                raise TimeoutError(f"rigd at {self.socket_path}: no {waiting_for}") from None
            except OSError as e:
                raise RigConnectionError(
                    f"lost the connection to rigd at {self.socket_path}: {e}"
                ) from e
            if not chunk:
                raise RigConnectionError(
                    f"rigd at {self.socket_path} closed the connection (waiting for {waiting_for})"
                )
            self._buffer += chunk

    # --- reading the rig --------------------------------------------------------------------

    def status(self) -> Status:
        """The rig's state: table, INS, power, supervisor, procedure, owner."""
        return cast(Status, self.call("status"))

    def methods(self) -> list[MethodInfo]:
        """Every method with its access rule and parameter schema (``api.methods``)."""
        return cast(list[MethodInfo], self.call("api.methods")["methods"])

    def ins_parameters(self) -> InsParameters:
        """The INS's identity, pending and active misalignment sets and CRCs."""
        return cast(InsParameters, self.call("ins.parameters", timeout=max(self.timeout, 30)))

    def sessions(self, limit: int = 50, before: str | None = None) -> list[SessionEntry]:
        """The latest ``limit`` sessions (1 to 1000) with their outcome, oldest first; with
        ``before`` (a session id) those older than it. ``sessions_page`` also says whether
        there are older ones."""
        return self.sessions_page(limit, before)["sessions"]

    def sessions_page(self, limit: int = 50, before: str | None = None) -> SessionPage:
        """One page of ``sessions.list``: ``sessions`` (oldest first), ``total``, ``older`` and
        ``next_before``, the id to pass as ``before`` for the page of older sessions (None when
        there are none). Every session, page by page::

            page = rig.sessions_page(1000)
            while page["next_before"]:
                page = rig.sessions_page(1000, before=page["next_before"])
        """
        params: dict[str, Any] = {"limit": limit}
        if before is not None:
            params["before"] = before
        return cast(SessionPage, self.call("sessions.list", params))

    def session(self, session_id: str) -> RunResult:
        """A session's result.json (for a run that did not finish, what it left)."""
        return cast(RunResult, self.call("sessions.show", {"id": session_id}))

    def procedure_status(self) -> ProcedureStatus:
        """The running or the last procedure: name, session, step, outcome."""
        return cast(ProcedureStatus, self.call("procedure.status"))

    # --- commanding the rig (motion: this client becomes the owner) ---------------------------

    def enable(self, on: bool = True) -> None:
        """Switches the table's drives on or off; answers once they followed."""
        self.call("table.enable", {"on": on}, timeout=max(self.timeout, 30))

    def power(self, on: bool = True) -> None:
        """Switches the INS's power relay; answers once the relay followed."""
        self.call("ins.power", {"on": on}, timeout=max(self.timeout, 30))

    def move(
        self,
        *,
        pose: Pose | Mapping[str, float] | None = None,
        axes: AxesTarget | Mapping[str, float] | None = None,
        speed_dps: float | None = None,
        accel_dps2: float | None = None,
        wait: bool = True,
        timeout_s: float | None = None,
    ) -> MoveResult:
        """Moves the housing to ``pose`` {roll, pitch, heading}, or the axes to ``axes``
        {inner, middle?, outer} (exactly one of them), and returns {target, position}. With
        ``wait`` (the default) it answers when in position; not there within ``timeout_s``
        (default 120 s) the table is stopped and :class:`~rigclient.DeviceError` is raised. The
        drives must be on (:meth:`enable`), else :class:`~rigclient.SafetyRefusal`."""
        if (pose is None) == (axes is None):
            raise ValueError(
                "move: give exactly one of pose={roll, pitch, heading} "
                "or axes={inner, middle?, outer}"
            )
        params: dict[str, Any] = {"pose": dict(pose)} if pose is not None else {}
        if axes is not None:
            params["axes"] = dict(axes)
        options = {"speed_dps": speed_dps, "accel_dps2": accel_dps2, "timeout_s": timeout_s}
        for key, value in options.items():
            if value is not None:
                params[key] = value
        params["wait"] = wait
        # with wait, rigd answers within timeout_s (default 120 s), or fails the move then
        answer_within = (120.0 if timeout_s is None else timeout_s) + 10.0 if wait else 0.0
        moved = self.call("table.move", params, timeout=max(answer_within, self.timeout))
        return cast(MoveResult, moved)

    def rate(self, axis: str, rate_dps: float, *, accel_dps2: float | None = None) -> None:
        """Turns one continuous axis (``inner``, ``middle``, ``outer``) at a constant rate."""
        params: dict[str, Any] = {"axis": axis, "rate_dps": rate_dps}
        if accel_dps2 is not None:
            params["accel_dps2"] = accel_dps2
        self.call("table.rate", params)

    def hold(self, axis: str | None = None) -> None:
        """Stops and holds one axis, or all."""
        self.call("table.hold", {} if axis is None else {"axis": axis})

    def fault_reset(self) -> None:
        """Clears the table's latched faults whose cause is gone."""
        self.call("table.fault_reset")

    def capture(
        self,
        duration_s: float | None = None,
        name: str | None = None,
        *,
        until_sigma_deg: float | None = None,
        max_s: float | None = None,
        min_s: float | None = None,
    ) -> Capture:
        """Averages the INS's attitude (a manual capture) for ``duration_s`` seconds, or until
        the standard error of its mean is at most ``until_sigma_deg`` on every axis, within
        ``max_s`` and not before ``min_s`` (default 1 s): the answer's ``sigma_reached`` says
        whether it got there. Give exactly one of ``duration_s`` and ``until_sigma_deg``; rigd
        checks them as a procedure's capture step (:class:`~rigclient.InvalidParams`)."""
        given = {
            "duration_s": duration_s,
            "until_sigma_deg": until_sigma_deg,
            "max_s": max_s,
            "min_s": min_s,
            "name": name,
        }
        params: dict[str, Any] = {k: v for k, v in given.items() if v is not None}
        longest = max(duration_s or 0.0, max_s or 0.0)
        captured = self.call("capture", params, timeout=max(self.timeout, longest + 60))
        return cast(Capture, captured)

    def release(self) -> None:
        """Gives up motion ownership, so another client may command the rig."""
        self.call("release")

    # --- safety: allowed to every client, always ----------------------------------------------

    def stop(self) -> None:
        """Controlled stop of every axis; also aborts a running procedure."""
        self.call("table.stop", timeout=max(self.timeout, 30))

    def abort(self) -> None:
        """Aborts the running procedure (its teardown still runs); :meth:`wait` then raises
        :class:`~rigclient.RunFailed` with outcome ``aborted``."""
        self.call("procedure.abort")

    # --- procedures -------------------------------------------------------------------------

    def validate(self, procedure: str | os.PathLike[str], **params: ParamValue) -> Validated:
        """Checks a procedure file against this rig (nothing moves); raises
        :class:`~rigclient.ProcedureInvalid` with ``errors`` when it is not valid."""
        return cast(Validated, self.call("procedure.validate", _run_params(procedure, params)))

    def plan(
        self, procedure: str | os.PathLike[str], *, order: bool = False, **params: ParamValue
    ) -> Plan:
        """Predicts a procedure's run with rigd's configuration, from where the table stands:
        its timeline and duration, the result sigmas and what each pose contributes (nothing
        moves). With ``order`` it also looks for the station order with the least travel (the
        file is not rewritten). Keyword arguments are the procedure's parameters, as for
        :meth:`run`; raises :class:`~rigclient.ProcedureInvalid` when the file is not valid."""
        request = _run_params(procedure, params)
        if order:
            request["order"] = True
        return cast(Plan, self.call("procedure.plan", request, timeout=max(self.timeout, 60)))

    def start(self, procedure: str | os.PathLike[str], **params: ParamValue) -> Started:
        """Starts a procedure with its parameters (``capture_s=2``) and returns {session, path}
        at once; :meth:`wait` waits for its result."""
        started = self.call(
            "procedure.run", _run_params(procedure, params), timeout=max(self.timeout, 60)
        )
        return cast(Started, started)

    def wait(
        self, session: str | None = None, *, timeout: float | None = None, poll_s: float = 0.2
    ) -> RunResult:
        """Waits until the run of ``session`` (default: the running or last procedure) has ended
        and returns its result.json. Raises :class:`~rigclient.RunFailed` (with the result) when
        the outcome is not ``pass``, ``TimeoutError`` after ``timeout`` seconds (the run goes
        on: :meth:`abort` stops it)."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            st = self.procedure_status()
            if session is None:
                session = st.get("session")
                if not session:
                    raise LookupError(f"wait: no procedure has run on rigd at {self.socket_path}")
            if not (st["running"] and st.get("session") == session):
                break
            if deadline is not None and time.monotonic() >= deadline:
                raise TimeoutError(
                    f"procedure {st.get('name')} (session {session}) is still running, at "
                    f"step {st.get('step')}, after {timeout:g} s"
                )
            time.sleep(poll_s)
        result = self.session(session)
        if result.get("outcome") != "pass":
            raise RunFailed(result)
        return result

    def run(
        self,
        procedure: str | os.PathLike[str],
        *,
        timeout: float | None = None,
        **params: ParamValue,
    ) -> RunResult:
        """Runs a procedure to its end and returns its result (the session's result.json, with
        ``verify``, ``methods``, ``captures``, ...). Keyword arguments other than ``timeout``
        are the procedure's parameters (typed by its declarations). Raises
        :class:`~rigclient.RunFailed` when the outcome is not ``pass`` (the result is in
        ``e.result``), :class:`~rigclient.ProcedureInvalid` before anything moves when the file
        is not valid."""
        started = self.start(procedure, **params)
        return self.wait(started["session"], timeout=timeout)

    def restore(self, session: str, *, override_limit: str | None = None) -> dict[str, Any]:
        """Puts back the parameter set ``session`` found in the INS (an audited run of its own);
        ``override_limit`` is the recorded reason to restore a set beyond the misalignment limit."""
        params: dict[str, Any] = {"session": session}
        if override_limit is not None:
            params["override_limit"] = override_limit
        restored = self.call("ins.restore", params, timeout=max(self.timeout, 300))
        return cast(dict[str, Any], restored)

    # --- prompts: the operator in the loop (answer access: every client of the socket) --------

    def prompt(self) -> Prompt | None:
        """The running procedure's open prompt ``{prompt_id, step, name, text, picture,
        opened_at, timeout_s, fixture, pose}``, or ``None`` when none is open."""
        return cast("Prompt | None", self.call("procedure.prompt"))

    def wait_prompt(self, *, timeout: float | None = None, poll_s: float = 1.0) -> Prompt:
        """Waits until a prompt is open and returns it (at once if one is open already). It wakes
        on rigd's ``events`` (a ``prompt`` event) and asks ``procedure.prompt`` at least every
        ``poll_s`` seconds; after ``timeout`` seconds without one it raises ``TimeoutError``
        saying where the procedure is. The run waits for the answer: :meth:`answer`::

            prompt = rig.wait_prompt(timeout=600)
            print(prompt["text"])
            rig.answer(prompt["prompt_id"], note="turned against the stop")
        """
        if not poll_s > 0:
            raise ValueError(f"wait_prompt: poll_s must be above 0 s, got {poll_s}")
        deadline = None if timeout is None else time.monotonic() + timeout
        with self.subscribe("events") as events:
            while True:
                open_prompt = self.prompt()
                if open_prompt is not None:
                    return open_prompt
                left = None if deadline is None else deadline - time.monotonic()
                if left is not None and left <= 0:
                    raise TimeoutError(self._no_prompt(cast(float, timeout)))
                until = time.monotonic() + (poll_s if left is None else min(poll_s, left))
                while (n := events.next(max(0.0, until - time.monotonic()))) is not None:
                    if n.stream == "dropped" or n.params.get("kind") == "prompt":
                        break

    def _no_prompt(self, timeout: float) -> str:
        st = self.procedure_status()
        if st["running"]:
            where = f"procedure {st.get('name')} (session {st.get('session')}) is at step "
            where += str(st.get("step"))
        else:
            where = "no procedure is running (start one, or wait longer for another client's run)"
        return f"no prompt opened on rigd at {self.socket_path} within {timeout:g} s; {where}"

    def answer(
        self,
        prompt_id: str,
        answer: Literal["confirm", "abort"] = "confirm",
        *,
        note: str | None = None,
    ) -> Answered:
        """Answers the open prompt: ``confirm`` (the run goes on) or ``abort`` (the run is
        aborted; :meth:`wait` then raises :class:`~rigclient.RunFailed` with outcome
        ``aborted``). ``note`` (at most 500 bytes) is recorded with the answer, who gave it and
        when, in the session's result.json ``prompts``. A ``prompt_id`` that is not the open
        prompt's (an earlier one, or none is open) raises :class:`~rigclient.NotFound` naming
        the open one."""
        params: dict[str, Any] = {"prompt_id": prompt_id, "answer": answer}
        if note is not None:
            params["note"] = note
        return cast(Answered, self.call("procedure.answer", params))


class Subscription(Iterator[Notification]):
    """The notifications of some streams, as an iterator (see :meth:`Rig.subscribe`)."""

    def __init__(self, rig: Rig, streams: tuple[str, ...], timeout: float | None):
        self.streams = streams
        self.timeout = timeout
        self._rig = rig
        self._open = True
        self._queue: deque[Notification] = deque()

    def __iter__(self) -> Subscription:
        return self

    def __next__(self) -> Notification:
        if not self._open:
            raise StopIteration
        deadline = None if self.timeout is None else time.monotonic() + self.timeout
        return self._rig._next_notification(self, deadline)

    def next(self, timeout: float | None = None) -> Notification | None:
        """The next notification, or ``None`` when none came within ``timeout`` seconds (or the
        subscription is closed)."""
        if not self._open:
            return None
        try:
            deadline = None if timeout is None else time.monotonic() + timeout
            return self._rig._next_notification(self, deadline)
        except TimeoutError:
            return None

    def close(self) -> None:
        """Unsubscribes (streams no other subscription of the connection reads)."""
        if self._open:
            self._open = False
            self._queue.clear()
            self._rig._unsubscribe(self)

    def __enter__(self) -> Subscription:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        try:
            self.close()
        except (OSError, TimeoutError):
            if exc is None:
                raise


def _run_params(
    procedure: str | os.PathLike[str], params: Mapping[str, ParamValue]
) -> dict[str, Any]:
    # rigd reads the file itself, so it gets an absolute path.
    return {"path": os.path.abspath(os.fspath(procedure)), "set": dict(params)}
