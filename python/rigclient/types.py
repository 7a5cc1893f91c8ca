"""The shapes of rigd's answers and notifications (docs/api.md), as TypedDicts.

They describe what rigd sends; at run time they are plain dicts, so ``status["table"]["axes"]``
works as usual and a type checker knows that ``axes[0]["position_deg"]`` is a float. Keys the
daemon adds later are still in the dict, only unknown to the checker. Angles are in degrees,
rates in deg/s, times ISO 8601 UTC strings unless the name says otherwise.
"""

from __future__ import annotations

from typing import Any, Literal, NotRequired, TypedDict, Union

#: A procedure parameter value (``set``): typed by the procedure's declarations.
ParamValue = Union[str, float, bool, list[Union[str, float, bool]]]

#: The streams a client can subscribe to.
Stream = Literal["attitude", "table", "events", "progress"]

#: How a run ended (``result.json`` ``outcome``); ``running``/``interrupted`` for one that did not.
Outcome = Literal["pass", "fail", "aborted", "error", "running", "interrupted"]


class Pose(TypedDict):
    """The housing's attitude for ``move(pose=...)``: pitch in [-90, 90], the others in
    [-360, 360]."""

    roll: float
    pitch: float
    heading: float


class AxesTarget(TypedDict):
    """Table axis angles for ``move(axes=...)``, each in [-360, 360]."""

    inner: float
    middle: NotRequired[float]
    outer: float


class AxisAngles(TypedDict):
    inner: float
    middle: float
    outer: float


class MoveResult(TypedDict):
    """``table.move``: the commanded angles and where the axes are (a continuous axis takes the
    shortest way and reads in (-180, 180])."""

    target: AxisAngles
    position: AxisAngles


class Attitude(TypedDict):
    roll: float
    pitch: float
    heading: float


class Misalignment(TypedDict):
    """A canonical misalignment or residual; ``None`` for an axis a method cannot observe."""

    roll: float | None
    pitch: float | None
    yaw: float | None


class AxisStatus(TypedDict):
    axis: str
    position_deg: float
    rate_dps: float
    state: str
    fault: str


class TableStatus(TypedDict):
    present: bool  # false on a bench without a table (table: none); state is then "none"
    connected: bool
    axes: list[AxisStatus]
    interlock_closed: bool
    estop_ok: bool
    drives_enabled: bool
    remote: bool
    fault: bool
    state: NotRequired[str]


class InsStatus(TypedDict):
    node_state: str
    aligned: bool
    compensated: bool
    last_sample_age_s: float | None
    attitude_deg: Attitude | None
    counters: dict[str, int]
    can: NotRequired[dict[str, Any]]


class PowerStatus(TypedDict):
    on: bool
    power_good: bool
    load_current_ma: float
    connected: NotRequired[bool]
    state: NotRequired[str]


class SupervisorStatus(TypedDict):
    motion_allowed: bool
    refusal: str
    last_stop_reason: str


class RunningProcedure(TypedDict):
    running: bool
    name: str
    session: str
    step: str
    progress: float
    path: NotRequired[str]


class Owner(TypedDict):
    client: int
    name: str
    pid: int
    uid: int
    since: str


class ResultsStatus(TypedDict):
    """``status.results``: the results database, as of rigd's last attempt (``checked``)."""

    backend: Literal["sqlite", "postgresql"]
    database: str  # the file, or the connection string without its password
    reachable: bool | None  # None before rigd's first attempt
    last_error: str | None  # None while reachable
    checked: str | None
    queued: int  # sessions waiting to be recorded


class Status(TypedDict):
    """``status``: the whole rig at a glance."""

    version: str
    table: TableStatus
    ins: InsStatus
    power: PowerStatus
    supervisor: SupervisorStatus
    procedure: RunningProcedure | None
    owner: Owner | None
    results: ResultsStatus | None


class ProcedureStatus(TypedDict):
    """``procedure.status``: the running or the last procedure."""

    running: bool
    name: NotRequired[str]
    session: NotRequired[str]
    path: NotRequired[str]
    step: NotRequired[str]
    progress: NotRequired[float]
    outcome: NotRequired[Outcome]
    reason: NotRequired[str]


class Started(TypedDict):
    """``procedure.run``: the session the run writes, answered at once."""

    session: str
    path: str


class Validated(TypedDict):
    valid: bool
    name: str
    steps: int


class PlanStep(TypedDict):
    """One step of a plan's timeline (``detail``: "outer 180.0 deg: 4.00 s + 0.15 s in
    position", "INS aligning", ...)."""

    phase: str
    index: int
    name: str
    kind: str
    line: int
    start_s: float
    duration_s: float
    detail: str


class PlanByKind(TypedDict):
    move_s: float
    ins_s: float
    settle_s: float
    capture_s: float
    other_s: float


class PredictedSigma(TypedDict):
    """The predicted 1-sigma of one compute or estimate; ``None`` for an axis it cannot observe."""

    method: str
    roll: float | None
    pitch: float | None
    yaw: float | None


class PoseChange(TypedDict):
    result: str
    axis: str
    sigma_deg: float
    without_deg: float | None
    result_lost: bool


class PoseContribution(TypedDict):
    """What dropping one capture does to the results (only what changes)."""

    capture: str
    changes: list[PoseChange]


class OrderSuggestion(TypedDict):
    """A station order with less travel, for one run of stations (``plan(order=True)``)."""

    before: list[str]
    after: list[str]
    travel_before_s: float
    travel_after_s: float
    saving_s: float
    search: str


class PlanTiming(TypedDict):
    """The rig's own action times the plan used, and where each came from."""

    ins_boot_s: float
    ins_align_s: float
    in_position_s: float
    source: dict[str, str]


class Plan(TypedDict):
    """``procedure.plan``: what ``rigctl plan --json`` prints (docs/procedures.md, Planning), with
    rigd's configuration and from where the table stands; nothing moved."""

    procedure: str
    file: str
    against: str
    total_s: float
    by_kind: PlanByKind
    steps: list[PlanStep]
    sigma_deg: dict[str, PredictedSigma]
    #: Per imu-multiposition estimate, per parameter: ``{sigma, unit, tolerance}``.
    imu_sigma: dict[str, dict[str, Any]]
    best: str | None
    poses: list[PoseContribution]
    order: list[OrderSuggestion]
    ordered_total_s: float
    timing: PlanTiming
    notes: list[str]


class ProcedureProblem(TypedDict):
    """One entry of a 1005 error's ``data.errors``."""

    file: str
    line: int
    message: str


class CaptureWindow(TypedDict):
    """A capture's times in microseconds since the epoch (first/last sample: None if unknown)."""

    started: str
    finished: str
    first_sample_us: int | None
    last_sample_us: int | None
    started_us: int | None
    finished_us: int | None


class Xyz(TypedDict):
    x: float
    y: float
    z: float


class ImuMeans(TypedDict):
    """A capture's raw IMU means (``imu: true``), sensor axes (docs/sessions.md)."""

    angular_rate_dph: Xyz
    angular_rate_std_dph: Xyz
    angular_rate_sigma_dph: Xyz
    specific_force_mps2: Xyz
    specific_force_std_mps2: Xyz
    specific_force_sigma_mps2: Xyz
    samples: int
    lost: int
    duration_s: float
    temperature_c: float
    gyro_calibrated: bool
    accel_calibrated: bool


class Capture(TypedDict):
    """A capture's summary: the same object in the ``capture`` answer, the ``captures`` stream,
    result.json ``captures`` and the session's ``captures/<name>.json`` (docs/sessions.md)."""

    name: str
    mean_deg: Attitude
    quaternion: list[float]
    spread_deg: float
    std_deg: Misalignment
    mean_sigma_deg: Misalignment | None
    duration_s: float
    samples: int
    lost: int
    compensated: bool
    axes_deg: Any
    pose_deg: Any
    pose_quaternion: Any
    started: str
    finished: str
    window: CaptureWindow
    #: The raw IMU means over the window for a capture with ``imu: true``, else None.
    imu: ImuMeans | None
    #: Only in the ``capture`` answer with ``until_sigma_deg``: whether the mean got that precise
    #: (False: it ended at ``max_s``).
    sigma_reached: NotRequired[bool]


VerifyCheck = TypedDict(
    "VerifyCheck",
    {
        "name": str,
        "capture": str,
        "residual_deg": Misalignment,
        "tolerance_deg": Misalignment,
        "compensated": bool,
        "pass": bool,
    },
)
VerifyCheck.__doc__ = """One pose of a verification: residual = Euler321((C_box^N)^T C_out^N)."""

Verification = TypedDict(
    "Verification",
    {
        "pass": bool,
        "residual_deg": Misalignment,
        "tolerance_deg": Misalignment,
        "checks": list[VerifyCheck],
    },
)
Verification.__doc__ = """result.json ``verify``; ``residual_deg`` is the largest per axis."""


class Prompt(TypedDict):
    """``procedure.prompt``: the running procedure's open prompt (docs/api.md, Prompts); the
    ``events`` stream's ``prompt`` event carries the same fields. ``prompt_id`` is new for each
    prompt: answer with it (``Rig.answer``)."""

    prompt_id: str
    step: str  # where it is in the run: "main/3"
    name: str  # the step's name ("turn-180", or "prompt")
    text: str  # what the operator is asked to do
    picture: str | None  # its name in the procedure's directory, None without one
    opened_at: str
    timeout_s: float  # after this the run ends as an error naming the step
    fixture: str | None  # a station on a manual fixture's prompt: the fixture, None otherwise
    pose: Pose | None  # and the housing's pose asked for on it


class Answered(TypedDict):
    """``procedure.answer``: which prompt was answered, and how."""

    prompt_id: str
    step: str
    answer: Literal["confirm", "abort"]


class PromptRecord(TypedDict):
    """One answered prompt in result.json ``prompts``: ``by`` names the client as rigd describes
    it ("client 3 (operator, pid 1234, uid 1000)"), ``via`` its listener (``unix``, ``web``)."""

    step: str
    name: str
    text: str
    picture: str | None
    prompt_id: str
    answer: Literal["confirm", "abort"]
    note: str  # "" when none was given
    by: str
    via: str
    opened: str
    answered: str


class RunResult(TypedDict, total=False):
    """A run's record: the session's result.json (docs/procedures.md, "The run record")."""

    session: str
    procedure: str
    file: str
    parameters: dict[str, Any]
    outcome: Outcome
    reason: str
    started: str
    finished: str
    path: str
    interrupted: Any
    ins: dict[str, Any] | None
    misalignment_deg: Misalignment | None
    final: Any
    methods: dict[str, dict[str, Any]]
    comparison_deg: list[dict[str, Any]]
    upload: dict[str, Any] | None
    uploads: list[dict[str, Any]]
    verify: Verification | None
    steps: list[dict[str, Any]]
    prompts: list[PromptRecord]  # only when the run answered a prompt
    captures: list[Capture]


class SessionEntry(TypedDict):
    id: str
    path: str
    procedure: str
    outcome: Outcome
    started: str


class SessionPage(TypedDict):
    """``sessions.list``: a page of sessions, oldest first, and what is older."""
    sessions: list[SessionEntry]
    total: int  # sessions in the directory
    older: int  # sessions older than the page's first
    more: bool
    next_before: str | None  # pass as ``before`` for the older page; None: no more


class InsParameterSet(TypedDict):
    roll: float
    pitch: float
    yaw: float
    enabled: bool


class InsParameters(TypedDict):
    """``ins.parameters``: identity, pending and active sets, CRCs as ``"0x%08x"``."""

    identity: dict[str, Any]
    pending: InsParameterSet
    active: InsParameterSet
    stored_crc: str
    expected_crc: str
    active_crc: str


class MethodParam(TypedDict):
    name: str
    type: str
    required: bool
    min: NotRequired[float]
    max: NotRequired[float]
    choices: NotRequired[list[str]]
    fields: NotRequired[list[MethodParam]]
    max_length: NotRequired[int]
    doc: NotRequired[str]


class MethodInfo(TypedDict):
    """One method of ``api.methods``."""

    name: str
    summary: str
    access: Literal["read", "answer", "motion", "safety"]
    params: list[MethodParam]
    exactly_one_of: NotRequired[list[list[str]]]


class AttitudeSample(TypedDict):
    """An ``attitude`` notification, at the INS's rate."""

    time: str
    roll: float
    pitch: float
    heading: float
    status: int
    counter: NotRequired[int]
    aligned: bool
    compensated: bool


class TableAxis(TypedDict):
    axis: str
    position_deg: float
    rate_dps: float
    state: str


class TableUpdate(TypedDict):
    """A ``table`` notification, about 10 Hz: each axis' position, rate and state (``moving``,
    ``in_position``, ``holding``, ...)."""

    axes: list[TableAxis]
    drives_enabled: bool
    interlock_closed: bool


class Event(TypedDict):
    """An ``events`` notification: ``kind`` is e.g. ``procedure_finished``, ``supervisor_stop``,
    ``step``, ``capture``, ``drives``; ``prompt`` (with a :class:`Prompt` 's fields),
    ``prompt_answered``, ``prompt_timeout``, ``prompt_closed`` for a procedure's prompts."""

    time: str
    kind: str
    message: str


class Progress(TypedDict):
    """A ``progress`` notification of the running procedure."""

    session: str
    step: str
    fraction: float
    message: str
