// The rig dashboard: a control-API connection over the WebSocket /ws (docs/dashboard.md).
// Streams: attitude (25 Hz for the plot), table, progress, events, captures; `status` every
// 200 ms for the flags and the procedure, the latest 50 of `sessions.list` every 2 s (a page:
// rigd answers it from its index of the sessions, not a scan of the directory). The open prompt
// (procedure.prompt) when the page connects and every second, and at once from the `prompt`
// event; closed by prompt_answered, prompt_timeout and prompt_closed. Only table.stop,
// procedure.abort and procedure.answer are ever sent that change anything, the last only when
// GET /access says this dashboard may (a listener with a token); rigd refuses the rest anyway.
"use strict";

const PLOT_SECONDS = 60;
const STATUS_MS = 200;
const SESSIONS_MS = 2000;
const SESSIONS_SHOWN = 50;
const PROMPT_MS = 1000;

const $ = (id) => document.getElementById(id);
let ws = null;
let nextId = 1;
const pending = new Map();
const points = [];  // {t: ms, roll, pitch, heading}
let statusBusy = false;
let sessionsBusy = false;
let timers = [];
let promptBusy = false;
let access = { may_answer: false, why: "" };

function call(method, params) {
  return new Promise((resolve, reject) => {
    if (!ws || ws.readyState !== WebSocket.OPEN) return reject(new Error("not connected"));
    const id = nextId++;
    pending.set(id, { resolve, reject });
    ws.send(JSON.stringify({ jsonrpc: "2.0", id, method, params: params || {} }));
  });
}

function text(id, value, good) {
  const el = $(id);
  el.textContent = value;
  el.className = good === undefined ? "" : good ? "good" : "bad";
}

function fixed(v, n) {
  return typeof v === "number" ? v.toFixed(n) : "–";
}

function yesNo(v, yes, no) {
  return v === undefined || v === null ? "–" : v ? yes : no;
}

function showAxes(axes) {
  const body = $("axes").tBodies[0];
  body.replaceChildren(...(axes || []).map((a) => {
    const tr = document.createElement("tr");
    tr.dataset.axis = a.axis;
    const fault = !a.fault || a.fault.startsWith("no fault") ? "none" : a.fault;
    for (const v of [a.axis, fixed(a.position_deg, 3), fixed(a.rate_dps, 3), a.state, fault]) {
      const td = document.createElement("td");
      td.textContent = v;
      tr.appendChild(td);
    }
    tr.children[1].className = "position";
    return tr;
  }));
}

function duration(s) {
  if (typeof s !== "number") return "–";
  s = Math.max(0, Math.round(s));
  const m = Math.floor(s / 60);
  return m > 0 ? `${m} min ${s % 60} s` : `${s} s`;
}

function showStatus(st) {
  const t = st.table || {};
  const sv = st.supervisor || {};
  if (t.axes) showAxes(t.axes);
  if (!t.connected) showAxes([]);
  if (t.present === false) {
    // A bench without a table (table: none): nothing to show, and nothing is wrong.
    for (const id of ["interlock", "estop", "remote", "drives"]) text(id, "no table");
    text("faults", "none: table: none in rigd's configuration");
    text("verdict", "no table: procedures on manual fixtures run");
  } else {
    text("interlock", yesNo(t.interlock_closed, "closed", "OPEN"), t.interlock_closed);
    text("estop", yesNo(t.estop_ok, "ok", "PRESSED"), t.estop_ok);
    text("remote", yesNo(t.remote, "remote", "local"), t.remote);
    text("drives", yesNo(t.drives_enabled, "on", "off"));
    text("faults", t.connected ? (t.fault ? "FAULT" : "none") : "table not connected",
         t.connected ? !t.fault : false);
    text("verdict", sv.motion_allowed ? "motion allowed" : "refused: " + (sv.refusal || "?"),
         !!sv.motion_allowed);
  }
  text("last-stop", sv.last_stop_reason || "none");
  const ins = st.ins || {};
  text("node-state", ins.node_state || "–", ins.node_state === "operational");
  text("aligned", yesNo(ins.aligned, "aligned", "not aligned"), ins.aligned);
  text("compensated", yesNo(ins.compensated, "active", "off"));
  const p = st.procedure;
  if (p && p.running) {
    $("procedure").textContent =
      `${p.name}: step ${p.step || "starting"} — ${Math.round(100 * (p.overall || 0))} %, ` +
      `${duration(p.elapsed_s)} elapsed, ${p.time_left_s == null ? "time left unknown" : duration(p.time_left_s) + " left"}`;
    $("progress").value = p.overall || 0;
  } else {
    $("procedure").textContent = "none running";
    $("progress").value = 0;
  }
}

function showSessions(page) {
  const body = $("sessions").tBodies[0];
  const rows = (page.sessions || []).slice().reverse().map((s) => {
    const tr = document.createElement("tr");
    for (const v of [s.id, s.procedure, s.outcome]) {
      const td = document.createElement("td");
      td.textContent = v;
      tr.appendChild(td);
    }
    const td = document.createElement("td");
    const a = document.createElement("a");
    a.href = "/sessions/" + encodeURIComponent(s.id) + "/report";
    a.textContent = "report";
    a.target = "_blank";
    td.appendChild(a);
    tr.appendChild(td);
    return tr;
  });
  body.replaceChildren(...rows);
  const total = page.total || 0;
  $("sessions-more").textContent = total > rows.length
    ? `the latest ${rows.length} of ${total} sessions (rigctl sessions --before ID lists older ones)`
    : "";
}

function showPrompt(p) {
  const panel = $("prompt-panel");
  if (!p || !p.prompt_id) {
    panel.hidden = true;
    panel.dataset.promptId = "";
    return;
  }
  if (panel.dataset.promptId !== p.prompt_id) $("prompt-note").value = "";
  panel.dataset.promptId = p.prompt_id;
  $("prompt-step").textContent = p.step || "";
  $("prompt-name").textContent = p.name || "";
  $("prompt-text").textContent = p.text || "";
  // The picture stays on the rig's computer: the dashboard serves only its own page.
  $("prompt-picture").hidden = !p.picture;
  $("prompt-picture").textContent = p.picture
    ? `picture: ${p.picture} (in the procedure's directory on the rig's computer; ` +
      "rigctl prompt names it)" : "";
  const opened = Date.parse(p.opened_at || "");
  $("prompt-timeout").textContent = typeof p.timeout_s === "number" && !isNaN(opened)
    ? `times out at ${new Date(opened + 1000 * p.timeout_s).toLocaleTimeString()}` : "";
  for (const id of ["prompt-confirm", "prompt-abort", "prompt-note"]) $(id).disabled = !access.may_answer;
  $("prompt-readonly").hidden = access.may_answer;
  $("prompt-readonly").textContent = access.may_answer ? "" : (access.why ||
    "answer with rigctl confirm on the rig's computer");
  panel.hidden = false;
}

function pollPrompt() {
  if (promptBusy) return;
  promptBusy = true;
  call("procedure.prompt").then(showPrompt, () => {}).finally(() => { promptBusy = false; });
}

function answer(what) {
  const id = $("prompt-panel").dataset.promptId;
  if (!id) return;
  const params = { prompt_id: id, answer: what };
  const note = $("prompt-note").value.trim();
  if (note) params.note = note;
  const label = what === "confirm" ? "Confirm" : "Abort (prompt)";
  call("procedure.answer", params).then(
    () => { $("action-result").textContent = `${label}: done`; pollPrompt(); },
    (e) => { $("action-result").textContent = `${label}: ${e.message}`; pollPrompt(); });
}

function addEvent(e) {
  const li = document.createElement("li");
  li.textContent = `${(e.time || "").slice(11, 19)} ${e.kind}: ${e.message}`;
  const list = $("events");
  list.prepend(li);
  while (list.children.length > 200) list.lastChild.remove();
}

function addCapture(c) {
  const tr = document.createElement("tr");
  const m = c.mean_deg || {};
  const s = c.mean_sigma_deg;  // null below 16 samples
  const sigma = s ? Math.max(s.roll, s.pitch, s.yaw) : null;
  for (const v of [(c.finished || "").slice(11, 19), c.name, c.samples, fixed(c.duration_s, 1),
                   fixed(c.spread_deg, 4), fixed(sigma, 5),
                   `${fixed(m.roll, 4)} / ${fixed(m.pitch, 4)} / ${fixed(m.heading, 4)}`]) {
    const td = document.createElement("td");
    td.textContent = v;
    tr.appendChild(td);
  }
  const body = $("captures").tBodies[0];
  body.prepend(tr);
  while (body.children.length > 100) body.lastChild.remove();
}

function onAttitude(a) {
  const now = Date.now();
  points.push({ t: now, roll: a.roll, pitch: a.pitch, heading: a.heading });
  while (points.length && points[0].t < now - PLOT_SECONDS * 1000) points.shift();
  text("attitude", `${fixed(a.roll, 3)} / ${fixed(a.pitch, 3)} / ${fixed(a.heading, 3)}`);
  text("aligned", a.aligned ? "aligned" : "not aligned", a.aligned);
  text("compensated", a.compensated ? "active" : "off");
}

function onNotification(m) {
  const p = m.params || {};
  switch (m.method) {
    case "attitude": return onAttitude(p);
    case "table": return showAxes(p.axes);
    case "events":
      if (p.kind === "prompt") showPrompt(p);
      else if (["prompt_answered", "prompt_timeout", "prompt_closed"].includes(p.kind) &&
               p.prompt_id === $("prompt-panel").dataset.promptId) showPrompt(null);
      return addEvent(p);
    case "captures": return addCapture(p);
    case "progress":
      $("progress").value = typeof p.overall === "number" ? p.overall : $("progress").value;
      return;
    default: return;
  }
}

function onLine(line) {
  const m = JSON.parse(line);
  for (const one of Array.isArray(m) ? m : [m]) {
    if (one.id !== undefined && one.id !== null && pending.has(one.id)) {
      const { resolve, reject } = pending.get(one.id);
      pending.delete(one.id);
      if (one.error) reject(new Error(one.error.message)); else resolve(one.result);
    } else if (one.method) {
      onNotification(one);
    }
  }
}

function draw() {
  // One strip per angle, each scaled to its own range over the window.
  const canvas = $("plot");
  const g = canvas.getContext("2d");
  const w = canvas.width, h = canvas.height;
  g.clearRect(0, 0, w, h);
  canvas.dataset.points = String(points.length);
  if (points.length < 2) return;
  const now = Date.now();
  const x = (t) => 48 + (w - 52) * (1 - (now - t) / (PLOT_SECONDS * 1000));
  const strip = h / 3;
  g.font = "11px sans-serif";
  [["roll", "#d32f2f"], ["pitch", "#1976d2"], ["heading", "#388e3c"]].forEach(([key, color], k) => {
    let lo = Infinity, hi = -Infinity;
    for (const p of points)
      if (typeof p[key] === "number") { lo = Math.min(lo, p[key]); hi = Math.max(hi, p[key]); }
    if (!(hi >= lo)) return;
    if (hi - lo < 0.01) { const mid = (hi + lo) / 2; lo = mid - 0.005; hi = mid + 0.005; }
    const top = k * strip + 4, span = strip - 8;
    const y = (v) => top + span - ((v - lo) / (hi - lo)) * span;
    g.fillStyle = "#667";
    g.fillText(hi.toFixed(3), 2, top + 9);
    g.fillText(lo.toFixed(3), 2, top + span);
    g.strokeStyle = "#e3e5e8";
    g.beginPath(); g.moveTo(0, (k + 1) * strip); g.lineTo(w, (k + 1) * strip); g.stroke();
    g.strokeStyle = color;
    g.beginPath();
    points.forEach((p, i) => (i ? g.lineTo(x(p.t), y(p[key])) : g.moveTo(x(p.t), y(p[key]))));
    g.stroke();
  });
}

function pollStatus() {
  if (statusBusy) return;
  statusBusy = true;
  call("status").then(showStatus, () => {}).finally(() => { statusBusy = false; });
}

function pollSessions() {
  if (sessionsBusy) return;
  sessionsBusy = true;
  call("sessions.list", { limit: SESSIONS_SHOWN }).then(showSessions, () => {})
    .finally(() => { sessionsBusy = false; });
}

function connect() {
  const url = (location.protocol === "https:" ? "wss://" : "ws://") + location.host + "/ws";
  ws = new WebSocket(url);
  ws.onopen = () => {
    text("link", "live", true);
    document.body.dataset.connected = "true";
    call("subscribe", { streams: ["attitude"], max_rate_hz: 25 }).catch(() => {});
    call("subscribe", { streams: ["table", "events", "progress", "captures"] }).catch(() => {});
    fetch("/access", { cache: "no-store" }).then((r) => r.json()).then((a) => {
      access = a;
      pollPrompt();
    }, () => {});
    pollStatus();
    pollSessions();
    pollPrompt();
    timers = [setInterval(pollStatus, STATUS_MS), setInterval(pollSessions, SESSIONS_MS),
              setInterval(pollPrompt, PROMPT_MS)];
  };
  ws.onmessage = (e) => {
    for (const line of String(e.data).split("\n")) if (line) onLine(line);
  };
  ws.onclose = () => {
    document.body.dataset.connected = "false";
    text("link", "disconnected: reconnecting…", false);
    timers.forEach(clearInterval);
    timers = [];
    for (const { reject } of pending.values()) reject(new Error("disconnected"));
    pending.clear();
    statusBusy = sessionsBusy = promptBusy = false;
    setTimeout(connect, 1000);
  };
}

function action(method, label) {
  call(method).then(
    () => { $("action-result").textContent = `${label}: done`; },
    (e) => { $("action-result").textContent = `${label}: ${e.message}`; });
}

document.addEventListener("DOMContentLoaded", () => {
  $("stop").addEventListener("click", () => action("table.stop", "Stop"));
  $("abort").addEventListener("click", () => action("procedure.abort", "Abort"));
  $("prompt-confirm").addEventListener("click", () => answer("confirm"));
  $("prompt-abort").addEventListener("click", () => answer("abort"));
  setInterval(draw, 200);
  connect();
});
