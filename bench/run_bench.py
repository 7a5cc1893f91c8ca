#!/usr/bin/python3
"""Runs every benchmark of docs/performance.md and prints one table (or, with --json, one JSON
object). scripts/bench builds the programs and calls this; see docs/performance.md.

Every process it starts is bounded (a timeout on each wait, kill at the end), everything is on
loopback, and figures are printed, never asserted: PASS/MISS is a comparison with the targets.
"""
import argparse
import datetime
import json
import os
import platform
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

import load_bench
import scale_bench

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "python"))
import long_procedure  # noqa: E402
import many_sessions  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
PY = "/usr/bin/python3"

TARGETS = {
    "ingest_fps": 100000,
    "latency_p99_ms": 2.0,
    "polls_per_s": 200,
    "ack_p99_ms": 5.0,
    "procedure_overhead_pct": 2.0,
    "idle_cpu_pct": 2.0,
    "ratio": 10.0,
    "client_cpu_pct": 0.5,
    "rate_cost_ratio": 0.1,
    "status_under_load_ms": 50,
    "heartbeat_gap_ms": 400,
}


class StreamsOnly(Exception):
    """--streams-only: the rest of the run is skipped."""


def log(*a):
    print(*a, file=sys.stderr, flush=True)


def percentile(values, p):
    if not values:
        return None
    v = sorted(values)
    return v[min(len(v) - 1, int(p * (len(v) - 1) + 0.5))]


def cpu_ns(pid):
    """Time on a CPU of every thread of pid, in ns (/proc/PID/task/*/schedstat, first field).

    utime + stime of /proc/PID/stat count in clock ticks (10 ms): over a 7 s window that is
    0.14 % of a core, as large as the figures measured; schedstat counts nanoseconds."""
    total = 0
    for task in os.listdir(f"/proc/{pid}/task"):
        try:
            with open(f"/proc/{pid}/task/{task}/schedstat") as f:
                total += int(f.read().split()[0])
        except (OSError, ValueError, IndexError):
            pass  # a thread that ended meanwhile
    return total


def rss_kb(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return None


def rss_over_capture(pid, rate, seconds, points, early):
    """`points` samples of pid's RSS spread over `seconds` (each `early` s before its point), each
    with the capture samples recorded by then (a sample is 4 frames at `rate` frames/s)."""
    samples = []
    t0 = time.monotonic()
    for k in range(1, points + 1):
        target = t0 + seconds * k / points - early
        time.sleep(max(0.0, target - time.monotonic()))
        samples.append({"capture_samples": int(rate / 4 * (time.monotonic() - t0)),
                        "rss_kb": rss_kb(pid)})
    return samples


def last_json(text):
    for line in reversed(text.splitlines()):
        line = line.strip()
        if line.startswith("{"):
            try:
                return json.loads(line)
            except ValueError:
                pass
    return None


def collect(proc):
    """Reads proc's stdout on a thread into proc.lines (so waits never block on a pipe)."""
    proc.lines = []

    def run():
        for line in proc.stdout:
            proc.lines.append(line)

    proc.reader = threading.Thread(target=run, daemon=True)
    proc.reader.start()
    return proc


def wait_line(proc, needle, timeout):
    """Waits until proc printed a line containing needle (or timeout); returns that line."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for line in list(proc.lines):
            if needle in line:
                return line
        if proc.poll() is not None and not proc.reader.is_alive():
            break
        time.sleep(0.02)
    return None


def stop(proc, timeout=5):
    if proc is None or proc.poll() is not None:
        return
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(5)


class Bench:
    def __init__(self, args):
        self.args = args
        self.bin = os.path.join(args.build, "bin")
        self.clients = [c for c in args.clients.split(",") if c]
        self.tmp = tempfile.mkdtemp(prefix="rig-bench-")
        self.procs = []
        self.rigd_next_index = 0
        os.makedirs(self.path("procedures"))  # procedures the bench writes (rigd may run them)
        # What bench/load_bench.py uses of this module.
        self.rpc_class, self.cpu_ns, self.wait_line, self.stop = Rpc, cpu_ns, wait_line, stop

    def path(self, name):
        return os.path.join(self.tmp, name)

    def spawn(self, argv, stderr_name):
        err = open(self.path(stderr_name), "w")
        p = collect(subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=err, text=True))
        self.procs.append(p)
        return p

    def cleanup(self):
        for p in self.procs:
            stop(p)
        if not self.args.keep:
            shutil.rmtree(self.tmp, ignore_errors=True)

    # ---- the simulator and rigd ---------------------------------------------------------------
    def start_sim(self, tag):
        p = self.spawn([os.path.join(self.bin, "rig-sim"), "--config",
                        os.path.join(ROOT, "config/sim.yaml"), "--modbus-port", "0",
                        "--can-port", "0", "--state-dir", self.path(f"sim-{tag}")],
                       f"sim-{tag}.err")
        line = wait_line(p, "rig-sim ready", 20)
        if not line:
            raise RuntimeError(f"rig-sim did not start: see {self.path(f'sim-{tag}.err')}")
        fields = dict(f.split("=", 1) for f in line.split()[2:])
        return {"proc": p, "modbus": int(fields["modbus"].rsplit(":", 1)[1]),
                "can": int(fields["can"].rsplit(":", 1)[1]), "control": fields["control"]}

    def start_rigd(self, sim, tag):
        cfg, sock, web = self.rigd_config(sim, tag)
        p = self.spawn([os.path.join(self.bin, "rigd"), "--config", cfg, "--socket", sock,
                        "--log-level", "warn"], f"rigd-{tag}.err")
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            if os.path.exists(sock):
                try:
                    c = Rpc(sock)
                    st = c.call("status")
                    c.close()
                    if st.get("table", {}).get("connected"):
                        return {"proc": p, "socket": sock, "web": web,
                                "sessions": self.path(f"sessions-{tag}")}
                except OSError:
                    pass
            if p.poll() is not None:
                break
            time.sleep(0.1)
        raise RuntimeError(f"rigd did not come up: see {self.path(f'rigd-{tag}.err')}")

    def rigd_config(self, sim, tag):
        """rigd's configuration for rig-sim's ports, sessions in sessions-TAG: (file, socket,
        the dashboard's host:port or None)."""
        with open(os.path.join(ROOT, "config/rig-sim.yaml")) as f:
            text = f.read()
        text = text.replace("profile: tables/", "profile: " + os.path.join(ROOT, "config/tables/"))
        text = text.replace("port: 1502", f"port: {sim['modbus']}")
        text = text.replace("port: 29536", f"port: {sim['can']}")
        text = text.replace("dir: ../sessions", "dir: " + self.path(f"sessions-{tag}"))
        web = None
        if "ws" in self.clients:
            with socket.socket() as s:  # the dashboard on a free port of loopback
                s.bind(("127.0.0.1", 0))
                web = f"127.0.0.1:{s.getsockname()[1]}"
            text += f"web: {{listen: {web}}}\n"
        # bench/procedures/record.yaml and the repository's procedures/full-calibration.yaml
        # and the bench's own (the 1000-station sweep of rigd under load)
        os.makedirs(self.path("procedures"), exist_ok=True)
        text += (f"procedure_dirs: [{os.path.join(HERE, 'procedures')}, "
                 f"{os.path.join(ROOT, 'procedures')}, {self.path('procedures')}]\n")
        cfg = self.path(f"rigd-{tag}.yaml")
        with open(cfg, "w") as f:
            f.write(text)
        return cfg, self.path(f"rigd-{tag}.sock"), web

    # ---- CAN: blaster and receivers -----------------------------------------------------------
    def blaster(self, port, rate, duration, times=None, first_index=0):
        argv = [os.path.join(self.bin, "rig-bench-blaster"), "--port", str(port), "--rate",
                str(rate), "--duration", str(duration), "--first-index", str(first_index)]
        if times:
            argv += ["--times", times]
        return collect(subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                                        text=True))

    def receiver(self, kind, port, expect, max_s, times=None, idle_ms=700):
        if kind == "cpp":
            argv = [os.path.join(self.bin, "rig-bench-receiver"), "--port", str(port), "--log",
                    self.path("cpp-can.log"), "--expect", str(expect), "--idle-ms", str(idle_ms),
                    "--max-s", str(max_s)]
            if times:
                argv += ["--times", times]
        else:
            argv = [PY, os.path.join(HERE, "python/receiver.py"), "--port", str(port), "--log",
                    self.path("py-can.log"), "--expect", str(expect), "--idle-ms", str(idle_ms),
                    "--max-s", str(max_s)]
        p = self.spawn(argv, f"rx-{kind}.err")
        if not wait_line(p, "ready", 15):
            stop(p)
            raise RuntimeError(f"{kind} receiver did not join the bus")
        time.sleep(0.2)
        return p

    def finish(self, proc, timeout):
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            stop(proc)
        proc.reader.join(5)
        return last_json("".join(proc.lines))

    def ingest_trial(self, kind, port, rate, duration):
        n = int(round(rate / 4 * duration))
        rx = self.receiver(kind, port, n, duration + 20)
        bl = self.blaster(port, rate, duration)
        sent = self.finish(bl, duration + 20)
        got = self.finish(rx, 25)
        if not sent or not got:
            return {"rate": rate, "pass": False, "why": "a process failed"}
        lag_s = (got["t_last_ns"] - sent["t_last_ns"]) / 1e9 if got["samples"] else None
        lost = sent["samples"] - got["samples"]
        ok = (lost == 0 and got["index_gaps"] == 0 and got["counter_gaps"] == 0
              and got["dropped"] == 0 and got["recorded_frames"] >= 4 * got["samples"]
              and lag_s is not None and lag_s < 0.25
              and sent["achieved_fps"] >= 0.95 * rate)
        cpu_us = (1e6 * got["cpu_s"] / got["rx_frames"]
                  if got.get("cpu_s") is not None and got["rx_frames"] else None)
        return {"rate": rate, "achieved_fps": sent["achieved_fps"], "sent": sent["samples"],
                "received": got["samples"], "lost": lost, "index_gaps": got["index_gaps"],
                "lag_s": lag_s, "cpu_s": got.get("cpu_s"), "cpu_us_per_frame": cpu_us,
                "pass": ok}

    @staticmethod
    def ramp(label, rates, trial, describe):
        """Runs trial(rate) at each rate in turn (a failed one once more: the machine is shared),
        logs each result as "  ingest <label> <rate> fps: ok (describe(t))", and stops at the
        first rate that fails twice."""
        best, trials = None, []
        for rate in rates:
            t = trial(rate)
            if not t["pass"]:
                t2 = trial(rate)
                t2["retry"] = True
                t = t2 if t2["pass"] else t
            trials.append(t)
            log(f"  ingest {label} {rate} fps: {'ok' if t['pass'] else 'LOSS'} ({describe(t)})")
            if not t["pass"]:
                break
            best = t
        return {"max_zero_loss_fps": best["achieved_fps"] if best else 0, "trials": trials}

    def sweep(self, kind, port, rates, duration):
        def describe(t):
            cpu_us = t.get("cpu_us_per_frame")
            return (f"achieved {t.get('achieved_fps', 0):.0f}, lost {t.get('lost')}, "
                    f"lag {t.get('lag_s')}, "
                    f"cpu {cpu_us if cpu_us is None else round(cpu_us, 2)} us/frame")
        return self.ramp(kind, rates, lambda rate: self.ingest_trial(kind, port, rate, duration),
                         describe)

    # ---- ingest capacity: each receiver fed as fast as it reads -------------------------------
    def capacity_trial(self, kind, frames):
        """The receiver fed by `rig-bench-blaster --serve` as fast as it reads (TCP flow control
        paces the feed, nothing is lost): frames per second of its own wall time and CPU per
        frame, at saturation."""
        feed = collect(subprocess.Popen(
            [os.path.join(self.bin, "rig-bench-blaster"), "--serve", "--port", "0", "--frames",
             str(frames)], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True))
        self.procs.append(feed)
        line = wait_line(feed, "listening port=", 60)
        if not line:
            stop(feed)
            return {"frames": frames, "pass": False, "why": "the feed did not start"}
        port = int(line.split("port=")[1])
        rx = self.receiver(kind, port, frames // 4, 120, idle_ms=3000)
        got = self.finish(rx, 130)
        sent = self.finish(feed, 10)
        if not got or not sent:
            return {"frames": frames, "pass": False, "why": "a process failed"}
        span = (got["t_last_ns"] - got["t_first_ns"]) / 1e9
        ok = (got["samples"] == sent["samples"] and got["index_gaps"] == 0
              and got["counter_gaps"] == 0 and got["dropped"] == 0
              and got["recorded_frames"] >= 4 * got["samples"] and span > 0)
        return {"frames": frames, "samples": got["samples"], "span_s": span,
                "fps": got["rx_frames"] / span if span > 0 else None, "cpu_s": got.get("cpu_s"),
                "cpu_us_per_frame": (1e6 * got["cpu_s"] / got["rx_frames"]
                                     if got.get("cpu_s") is not None and got["rx_frames"]
                                     else None),
                "pass": ok}

    def capacity(self, kind, frames, trials=3):
        """The best of `trials` capacity trials (each on a fresh feed): on shared cores other
        work only slows a trial down, so the fastest is the receiver's capacity. The same rule
        for both receivers; for the ratio it is the conservative choice (python-can's trials
        spread more)."""
        runs = [self.capacity_trial(kind, frames) for _ in range(trials)]
        good = [t for t in runs if t["pass"]]
        return {"trials": runs, "best": max(good, key=lambda t: t["fps"]) if good else None}

    # ---- rigd ingest: counters through the API while a session records ------------------------

    def rigd_ingest_trial(self, rigd, port, rate, duration):
        c = Rpc(rigd["socket"])
        before = c.call("status")["ins"]["counters"]
        # rigd tracks the INS's sample counter across trials: each trial's blaster continues
        # the previous one's stream, so that only real losses count as counter gaps.
        bl = self.blaster(port, rate, duration + 1.0, first_index=self.rigd_next_index)
        time.sleep(0.3)
        run = c.call("procedure.run", {"path": os.path.join(HERE, "procedures/record.yaml"),
                                       "set": {"duration_s": duration}})
        sent = self.finish(bl, duration + 20)
        if sent:
            self.rigd_next_index += sent["samples"]
        status = c.wait_procedure(duration + 20)
        time.sleep(0.3)
        after = c.call("status")["ins"]["counters"]
        c.close()
        got = after.get("samples", 0) - before.get("samples", 0)
        gaps = after.get("counter_gaps", 0) - before.get("counter_gaps", 0)
        dropped = after.get("samples_dropped", 0) - before.get("samples_dropped", 0)
        recorded = None
        session_dir = os.path.join(rigd["sessions"], run.get("session", ""))
        can_log = os.path.join(session_dir, "can.log")
        if os.path.exists(can_log):
            with open(can_log, "rb") as f:
                recorded = sum(1 for _ in f)
        lost = (sent["samples"] - got) if sent else None
        ok = bool(sent) and lost == 0 and gaps == 0 and dropped == 0 and \
            status.get("outcome") == "pass" and recorded is not None and \
            sent["achieved_fps"] >= 0.95 * rate
        return {"rate": rate, "achieved_fps": sent["achieved_fps"] if sent else 0,
                "sent": sent["samples"] if sent else 0, "received": got, "lost": lost,
                "counter_gaps": gaps, "dropped": dropped, "recorded_lines": recorded,
                "outcome": status.get("outcome"), "reason": status.get("reason"), "pass": ok}

    def rigd_sweep(self, rigd, port, rates, duration):
        def describe(t):
            return (f"achieved {t['achieved_fps']:.0f}, lost {t['lost']}, "
                    f"gaps {t['counter_gaps']}, dropped {t['dropped']}, "
                    f"recorded {t['recorded_lines']}, outcome {t['outcome']}")
        return self.ramp("rigd", rates, lambda rate: self.rigd_ingest_trial(rigd, port, rate, duration),
                         describe)

    # ---- streaming at 100 Hz: latency, CPU -----------------------------------------------------
    def stream_cpp(self, port, seconds, window):
        times_tx, times_rx = self.path("tx-times"), self.path("rx-times")
        n = int(100 * seconds)
        rx = self.receiver("cpp", port, n, seconds + 20, times=times_rx)
        bl = self.blaster(port, 400, seconds, times=times_tx)
        cpu = self.cpu_window(rx.pid, window)
        self.finish(bl, seconds + 20)
        got = self.finish(rx, 25)
        lat = match_latency(times_tx, times_rx)
        return {"cpu_pct": cpu, "latency": lat, "samples": got["samples"] if got else 0}

    def stream_py(self, port, seconds, window):
        n = int(100 * seconds)
        rx = self.receiver("py", port, n, seconds + 20)
        bl = self.blaster(port, 400, seconds)
        cpu = self.cpu_window(rx.pid, window)
        self.finish(bl, seconds + 20)
        got = self.finish(rx, 25)
        return {"cpu_pct": cpu, "samples": got["samples"] if got else 0}

    def stream_floor(self, port, seconds, window):
        """The wake-up floor: rig-bench-floor only recv()s the same 100 Hz stream; its CPU is
        what being woken once per sample costs on this machine, for any receiver."""
        rx = self.spawn([os.path.join(self.bin, "rig-bench-floor"), "--port", str(port)],
                        "rx-floor.err")
        if not wait_line(rx, "ready", 15):
            stop(rx)
            raise RuntimeError("the floor receiver did not join the bus")
        time.sleep(0.2)
        bl = self.blaster(port, 400, seconds)
        cpu = self.cpu_window(rx.pid, window)
        sent = self.finish(bl, seconds + 20) or {}
        time.sleep(0.2)  # the last frames through rig-sim
        stop(rx)
        rx.reader.join(5)
        got = last_json("".join(rx.lines)) or {}
        span = (sent["t_last_ns"] - sent["t_first_ns"]) / 1e9 if sent.get("t_last_ns") else None
        return {"cpu_pct": cpu, "reads": got.get("reads"), "bytes": got.get("bytes"),
                "reads_per_s": got["reads"] / span if got.get("reads") and span else None}

    def stream_rounds(self, port, seconds, window, rounds):
        """The three 100 Hz receivers in turn, `rounds` times, each combined by `best_round`."""
        runs = {"lib": [], "py": [], "floor": []}
        for _ in range(rounds):
            runs["lib"].append(self.stream_cpp(port, seconds, window))
            runs["py"].append(self.stream_py(port, seconds, window))
            runs["floor"].append(self.stream_floor(port, seconds, window))
        return {key: best_round(rs) for key, rs in runs.items()}

    def stream_rigd(self, rigd, port, seconds, window, subscriber):
        """rigd streaming 100 Hz and recording it (a session of bench/procedures/record.yaml:
        can.log and the capture CSV), rigd's CPU meanwhile (the window lies inside the
        capture). With `subscriber`, one client of the attitude stream (rig-bench-subscriber,
        C++: the figure is rigd's, not an interpreter's scheduling) and the latency from the
        blaster's write to the subscriber parsing the notification: "api" on the socket, "api10"
        the same subscribed with max_rate_hz 10, "ws" a dashboard client on the WebSocket."""
        times_tx, times_rx = self.path("rigd-tx-times"), self.path("rigd-rx-times")
        n = int(100 * seconds)
        sub = None
        if subscriber:
            way = (["--ws", rigd["web"]] if subscriber == "ws" else ["--socket", rigd["socket"]])
            rate = ["--max-rate-hz", "10"] if subscriber == "api10" else []
            sub = self.spawn([os.path.join(self.bin, "rig-bench-subscriber")] + way + rate +
                             ["--times", times_rx, "--expect", str(0 if rate else n),
                              "--max-s", str(seconds + 20)], "subscriber.err")
            if not wait_line(sub, "ready", 15):
                stop(sub)
                raise RuntimeError("rig-bench-subscriber did not subscribe to rigd")
        bl = self.blaster(port, 400, seconds, times=times_tx, first_index=self.rigd_next_index)
        c = Rpc(rigd["socket"])
        c.call("procedure.run", {"path": os.path.join(HERE, "procedures/record.yaml"),
                                 "set": {"duration_s": window + 1.5}})
        cpu = self.cpu_window(rigd["proc"].pid, window)
        sent = self.finish(bl, seconds + 20)
        if sent:
            self.rigd_next_index += sent["samples"]
        status = c.wait_procedure(20)
        c.close()
        out = {"cpu_pct": cpu, "recording": status.get("outcome"), "subscriber": subscriber}
        if sub:
            got = self.finish(sub, 25) or {}
            out.update({"latency": match_latency(times_tx, times_rx),
                        "samples": got.get("notifications", 0), "dropped": got.get("dropped")})
        return out

    def stream_rigd_rounds(self, rigd, port, seconds, window, rounds):
        """rigd's 100 Hz rounds, alternating without and with a subscriber so that the host's
        bursts fall on both alike: 'rigd' is streaming and recording (the issue's figure),
        'rigd_sub' the same with one client of the attitude stream (the latency figure),
        'rigd_sub10' with that client at max_rate_hz 10, 'rigd_ws' with one dashboard client on
        the WebSocket instead. A client's CPU is its round's less the round without."""
        keys = {"api": "rigd_sub", "api10": "rigd_sub10", "ws": "rigd_ws"}
        runs = {"rigd": []}
        runs.update({keys[c]: [] for c in self.clients})
        for _ in range(rounds):
            runs["rigd"].append(self.stream_rigd(rigd, port, seconds, window, None))
            for c in self.clients:
                runs[keys[c]].append(self.stream_rigd(rigd, port, seconds, window, c))
        return {key: best_round(rs) for key, rs in runs.items()}

    def cpu_window(self, pid, window):
        time.sleep(1.0)  # past start-up
        t0, c0 = time.monotonic(), cpu_ns(pid)
        time.sleep(window)
        return 100.0 * (cpu_ns(pid) - c0) / 1e9 / (time.monotonic() - t0)

    # ---- memory over capture length ------------------------------------------------------------
    def memory_cpp(self, port, rate, seconds, points):
        rx = self.receiver("cpp", port, 0, seconds + 10, idle_ms=1500)
        bl = self.blaster(port, rate, seconds)
        samples = rss_over_capture(rx.pid, rate, seconds, points, early=0.1)
        self.finish(bl, 20)
        self.finish(rx, 20)
        return flatness(samples)

    def memory_rigd(self, rigd, port, rate, seconds, points):
        c = Rpc(rigd["socket"])
        bl = self.blaster(port, rate, seconds + 1)
        time.sleep(0.3)
        run = c.call("procedure.run", {"path": os.path.join(HERE, "procedures/record.yaml"),
                                       "set": {"duration_s": seconds}})
        samples = rss_over_capture(rigd["proc"].pid, rate, seconds, points, early=0.2)
        self.finish(bl, 20)
        c.wait_procedure(20)
        c.close()
        out = flatness(samples)
        out["session"] = run.get("session")
        return out

    # ---- table -----------------------------------------------------------------------------------
    def table(self, sim):
        cpp = subprocess.run([os.path.join(self.bin, "rig-bench-table"), "--port",
                              str(sim["modbus"]), "--profile",
                              os.path.join(ROOT, "config/tables/generic-3axis.yaml")],
                             capture_output=True, text=True, timeout=60)
        py = subprocess.run([PY, os.path.join(HERE, "python/table_poll.py"), "--port",
                             str(sim["modbus"])], capture_output=True, text=True, timeout=60)
        return {"cpp": last_json(cpp.stdout), "py": last_json(py.stdout)}

    # ---- procedure overhead ----------------------------------------------------------------------
    def procedure(self, rigd):
        c = Rpc(rigd["socket"])
        run = c.call("procedure.run",
                     {"path": os.path.join(ROOT, "procedures/full-calibration.yaml")})
        status = c.wait_procedure(600, poll=0.5)
        c.close()
        result_path = os.path.join(rigd["sessions"], run["session"], "result.json")
        if not os.path.exists(result_path):
            return {"outcome": status.get("outcome"), "reason": status.get("reason")}
        with open(result_path) as f:
            result = json.load(f)
        return dict(procedure_overhead(result), session_dir=os.path.dirname(result_path))

    # ---- rigd under load (bench/load_bench.py) ----------------------------------------------
    def under_load(self):
        """Idle memory, then the heavy requests with a status probe beside them."""
        sim = self.start_sim("load")
        rigd = self.start_rigd(sim, "load")
        out = {}
        log("rigd's resident memory at idle")
        out["idle_memory"] = load_bench.idle_memory(rigd)
        log("a real session, then 5,000 copies of it (hard links)")
        bl = self.blaster(sim["can"], 400, 6, first_index=self.rigd_next_index)
        time.sleep(0.5)
        source = load_bench.session_of(Rpc, rigd, os.path.join(HERE, "procedures/record.yaml"))
        self.finish(bl, 20)
        ids = many_sessions.build(source, rigd["sessions"], 5000)
        big = self.path("procedures/sweep-1000.yaml")
        with open(big, "w") as f:
            f.write(long_procedure.procedure(1000))
        log("status while another client runs each heavy request")

        def sim_request(request):
            return sim_call(sim["control"], request)
        out["heavy"] = load_bench.heavy_load(Rpc, rigd, sim_request,
                                             load_bench.heavy_jobs(Rpc, rigd, big, ids))
        log("rigd's resident memory at idle again, after a run and the heavy requests")
        out["idle_memory_after"] = load_bench.idle_memory(rigd)
        stop(rigd["proc"])
        stop(sim["proc"])
        return out

    # ---- microbenchmarks ---------------------------------------------------------------------
    def micro(self):
        out = subprocess.run([os.path.join(self.bin, "rig-micro-bench"),
                              "--benchmark_format=json", "--benchmark_min_time=0.3"],
                             capture_output=True, text=True, timeout=300)
        data = json.loads(out.stdout)
        scale = {"ns": 1.0, "us": 1e3, "ms": 1e6, "s": 1e9}
        return {b["name"]: b["real_time"] * scale[b.get("time_unit", "ns")]
                for b in data["benchmarks"] if not b.get("error_occurred")}


class Rpc:
    """A tiny JSON-RPC 2.0 client of rigd's control socket (docs/icd.md §E): one object per line."""

    def __init__(self, path):
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.sock.settimeout(10)
        self.sock.connect(path)
        self.buf = b""
        self.next_id = 1
        self.pending = []

    def _line(self, timeout):
        self.sock.settimeout(timeout)
        while b"\n" not in self.buf:
            try:
                chunk = self.sock.recv(65536)
            except socket.timeout:
                return None
            if not chunk:
                raise OSError("rigd closed the connection")
            self.buf += chunk
        line, self.buf = self.buf.split(b"\n", 1)
        return json.loads(line)

    def wait_procedure(self, seconds, poll=0.1):
        """Polls procedure.status until no procedure runs or `seconds` passed: the last status."""
        deadline = time.monotonic() + seconds
        status = {}
        while time.monotonic() < deadline:
            status = self.call("procedure.status")
            if not status.get("running"):
                break
            time.sleep(poll)
        return status

    def call(self, method, params=None, timeout=30):
        rid = self.next_id
        self.next_id += 1
        self.sock.sendall((json.dumps({"jsonrpc": "2.0", "id": rid, "method": method,
                                       "params": params or {}}) + "\n").encode())
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            msg = self._line(max(0.01, deadline - time.monotonic()))
            if msg is None:
                continue
            if msg.get("id") == rid:
                if "error" in msg:
                    raise RuntimeError(f"rigd {method}: {msg['error'].get('message')}")
                return msg["result"]
            self.pending.append(msg)
        raise RuntimeError(f"rigd {method}: no reply within {timeout} s")

    def notifications(self, timeout):
        """(receive time in monotonic ns, message) of each notification until `timeout` passes
        without one (the time is taken as each line is parsed)."""
        out = [(time.monotonic_ns(), m) for m in self.pending]
        self.pending = []
        deadline = time.monotonic() + timeout
        while True:
            msg = self._line(max(0.001, deadline - time.monotonic()) if not out else 0.001)
            if msg is None:
                return out
            out.append((time.monotonic_ns(), msg))
            if len(out) > 10000:
                return out

    def close(self):
        self.sock.close()


def sim_call(path, request):
    """One request on rig-sim's control socket; its result, or None."""
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
        s.settimeout(10)
        s.connect(path)
        s.sendall((json.dumps(request) + "\n").encode())
        buf = b""
        while b"\n" not in buf:
            chunk = s.recv(65536)
            if not chunk:
                break
            buf += chunk
    reply = json.loads(buf.split(b"\n", 1)[0] or b"{}")
    return reply.get("result") if reply.get("ok") else None


def read_times(path):
    out = {}
    if os.path.exists(path):
        with open(path) as f:
            for line in f:
                i, t = line.split()
                out[int(i)] = int(t)
    return out


def summarize_latency(lat_ms, sent):
    if not lat_ms:
        return {"p50_ms": None, "p99_ms": None, "max_ms": None, "matched": 0, "sent": sent}
    return {"p50_ms": percentile(lat_ms, 0.5), "p99_ms": percentile(lat_ms, 0.99),
            "max_ms": max(lat_ms), "matched": len(lat_ms), "sent": sent}


def best_round(rounds):
    """One figure from repeated 100 Hz rounds: the least CPU and the lowest p99 of the rounds.
    On these shared cores other work only adds to a round, and for seconds at a time the same
    wake-ups cost several times the CPU (the host, not the process: the context switches per
    second stay the same), so the best round is the closest to the process's own cost: the
    same rule as the capacity figure's best of three, for every receiver alike. Every round is
    kept (cpu_rounds, p99_rounds) and the table prints their range."""
    out = dict(rounds[0])
    cpus = [x["cpu_pct"] for x in rounds if x.get("cpu_pct") is not None]
    out["cpu_rounds"] = [x.get("cpu_pct") for x in rounds]
    out["cpu_pct"] = min(cpus) if cpus else None
    lats = [x["latency"] for x in rounds
            if x.get("latency") and x["latency"].get("p99_ms") is not None]
    if lats:
        out["latency"] = min(lats, key=lambda lat: lat["p99_ms"])
        out["p99_rounds"] = [(x.get("latency") or {}).get("p99_ms") for x in rounds]
    return out


def match_latency(tx_path, rx_path):
    tx, rx = read_times(tx_path), read_times(rx_path)
    lat = [(rx[i] - t) / 1e6 for i, t in tx.items() if i in rx]
    return summarize_latency(lat, len(tx))


def flatness(samples):
    rss = [s["rss_kb"] for s in samples if s["rss_kb"]]
    # Flat: after the first point (start-up, buffers reaching their working size) RSS grows by
    # less than 1 MiB and 5 % over the rest of the capture.
    growth = max(rss[1:]) - rss[1] if len(rss) > 2 else None
    flat = growth is not None and growth < max(1024, 0.05 * rss[1])
    return {"points": samples, "growth_kb": growth, "flat": flat}


PHYSICAL_KINDS = ("power", "wait_ins", "move", "settle", "capture")


def parse_iso(text):
    return datetime.datetime.fromisoformat(text.replace("Z", "+00:00")).timestamp()


def procedure_overhead(result):
    wall = parse_iso(result["finished"]) - parse_iso(result["started"])
    physical, by_kind = 0.0, {}
    for s in result["steps"]:
        if not s.get("started") or not s.get("finished"):
            continue
        d = parse_iso(s["finished"]) - parse_iso(s["started"])
        if s["kind"] in PHYSICAL_KINDS:
            physical += d
            by_kind[s["kind"]] = by_kind.get(s["kind"], 0.0) + d
        else:
            by_kind[s["kind"]] = by_kind.get(s["kind"], 0.0) + d
    # An upload re-powers the INS: its off time and the INS's boot are physical waits too.
    repower = 0.0
    for u in result.get("uploads", []):
        repower += float(u.get("off_s", 1.0)) + 0.5 if isinstance(u, dict) else 0.0
    physical += repower
    return {"outcome": result["outcome"], "wall_s": wall, "physical_s": physical,
            "repower_s": repower, "by_kind_s": by_kind,
            "overhead_pct": 100.0 * (wall - physical) / physical if physical else None}


def machine():
    model = "unknown"
    with open("/proc/cpuinfo") as f:
        for line in f:
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    return {"nproc": os.cpu_count(), "cpu": model, "kernel": platform.release(),
            "date": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
            "loadavg": os.getloadavg()}


def fmt(v, spec="{:.1f}"):
    return "n/a" if v is None else spec.format(v)


def verdict(ok):
    return "n/a" if ok is None else ("PASS" if ok else "MISS")


def ingest_cost(ing):
    """CPU per frame of the rig libraries and python-can at the highest sweep rate both received
    without loss, and their ratio (reported; below saturation it is mostly the cost of waking
    up, so the 10x target is held against `capacity` instead)."""
    lib = {t["rate"]: t for t in ing.get("lib", {}).get("trials", []) if t.get("pass")}
    py = {t["rate"]: t for t in ing.get("py", {}).get("trials", []) if t.get("pass")}
    for rate in sorted(set(lib) & set(py), reverse=True):
        a, b = lib[rate].get("cpu_us_per_frame"), py[rate].get("cpu_us_per_frame")
        if a and b:
            return {"rate": rate, "lib_us": a, "py_us": b, "ratio": b / a}
    return None


def build_table(r):
    rows = []
    T = TARGETS
    ing = r.get("ingest", {})
    rig_ing = ing.get("rigd", {}).get("max_zero_loss_fps")
    lib_ing = ing.get("lib", {}).get("max_zero_loss_fps")
    py_ing = ing.get("py", {}).get("max_zero_loss_fps")
    rows.append(("socketcand ingest, rigd (frames/s, zero loss)", fmt(rig_ing, "{:.0f}"),
                 f">= {T['ingest_fps']}", verdict(None if rig_ing is None
                                                 else rig_ing >= T["ingest_fps"])))
    rows.append(("socketcand ingest, rig libraries (frames/s, zero loss)", fmt(lib_ing, "{:.0f}"),
                 f">= {T['ingest_fps']}", verdict(None if lib_ing is None
                                                 else lib_ing >= T["ingest_fps"])))
    rows.append(("socketcand ingest, python-can (frames/s, zero loss)", fmt(py_ing, "{:.0f}"),
                 "baseline", ""))
    best = rig_ing if rig_ing is not None else lib_ing
    ratio = best / py_ing if best and py_ing else None
    rows.append(("  max rate ratio rig / python (bound by the sender)", fmt(ratio, "{:.2f}x"),
                 "(reported)", ""))
    cap = r.get("capacity", {})
    cl, cp = (cap.get("lib") or {}).get("best"), (cap.get("py") or {}).get("best")
    rows.append(("ingest capacity, fed as fast as it reads (best of 3), rig libraries / "
                 "python-can (frames/s)", f"{fmt(cl and cl['fps'], '{:.0f}')} / "
                 f"{fmt(cp and cp['fps'], '{:.0f}')}", "baseline", ""))
    cap_ratio = cl["fps"] / cp["fps"] if cl and cp else None
    rows.append(("  ingest capacity ratio rig / python (zero loss, at saturation)",
                 fmt(cap_ratio, "{:.1f}x"), f">= {T['ratio']:.0f}x",
                 verdict(None if cap_ratio is None else cap_ratio >= T["ratio"])))
    if cl and cp:
        rows.append(("  CPU per frame at saturation, rig libraries / python-can (us)",
                     f"{cl['cpu_us_per_frame']:.2f} / {cp['cpu_us_per_frame']:.2f}",
                     "(reported)", ""))
    cost = ingest_cost(ing)
    if cost:
        rows.append((f"ingest CPU per frame at {cost['rate']:.0f} frames/s, rig libraries / "
                     "python-can (us)", f"{cost['lib_us']:.2f} / {cost['py_us']:.2f}",
                     "baseline", ""))
    cr_ing = cost["ratio"] if cost else None
    rows.append((f"  CPU per frame ratio python / rig at {cost['rate']:.0f} frames/s"
                 if cost else "  CPU per frame ratio python / rig at a common rate",
                 fmt(cr_ing, "{:.1f}x"), "(reported)", ""))
    st = r.get("stream", {})
    rounds = len(st.get("lib", st.get("rigd", {})).get("cpu_rounds") or [])
    best_of = f", best of {rounds}" if rounds > 1 else ""

    def spread(values, spec):
        """' (rounds a-b)' when there were several rounds."""
        v = [x for x in values or [] if x is not None]
        return f" (rounds {spec.format(min(v))}-{spec.format(max(v))})" if len(v) > 1 else ""

    for key, label in (("rigd_sub", "rigd -> API subscriber"),
                       ("rigd_ws", "rigd -> dashboard WebSocket client"),
                       ("lib", "rig libraries")):
        lat = st.get(key, {}).get("latency")
        if lat:
            rows.append((f"attitude latency p50 / p99, {label}{best_of} (ms)",
                         f"{fmt(lat['p50_ms'], '{:.3f}')} / {fmt(lat['p99_ms'], '{:.3f}')}"
                         + spread(st[key].get("p99_rounds"), "{:.2f}"),
                         f"p99 < {T['latency_p99_ms']}",
                         verdict(None if lat["p99_ms"] is None
                                 else lat["p99_ms"] < T["latency_p99_ms"])))
    tb = r.get("table", {})
    c, p = tb.get("cpp") or {}, tb.get("py") or {}
    rows.append(("table status polls/s, ModbusRateTable", fmt(c.get("polls_per_s"), "{:.0f}"),
                 f">= {T['polls_per_s']}", verdict(None if not c else
                                                  c["polls_per_s"] >= T["polls_per_s"])))
    rows.append(("table status polls/s, pymodbus", fmt(p.get("polls_per_s"), "{:.0f}"),
                 "baseline", ""))
    pr = c["polls_per_s"] / p["polls_per_s"] if c and p and p.get("polls_per_s") else None
    rows.append(("  poll ratio rig / python", fmt(pr, "{:.2f}x"), "(reported)", ""))
    rows.append(("command-to-ack p50 / p99, ModbusRateTable (ms)",
                 f"{fmt(c.get('ack_p50_ms'), '{:.3f}')} / {fmt(c.get('ack_p99_ms'), '{:.3f}')}",
                 f"p99 < {T['ack_p99_ms']}", verdict(None if not c else
                                                    c["ack_p99_ms"] < T["ack_p99_ms"])))
    rows.append(("command-to-ack p50 / p99, pymodbus (ms)",
                 f"{fmt(p.get('ack_p50_ms'), '{:.3f}')} / {fmt(p.get('ack_p99_ms'), '{:.3f}')}",
                 "baseline", ""))
    proc = r.get("procedure")
    if proc and proc.get("overhead_pct") is not None:
        rows.append(("procedure overhead, full calibration (% of physical waits)",
                     f"{proc['overhead_pct']:.2f} ({proc['wall_s']:.1f} s / "
                     f"{proc['physical_s']:.1f} s)", f"<= {T['procedure_overhead_pct']}",
                     verdict(proc["overhead_pct"] <= T["procedure_overhead_pct"])))
    else:
        why = (proc or {}).get("reason") or "not measured yet"
        rows.append(("procedure overhead, full calibration", why, "<= 2 %", "n/a"))
    for key, label in (("rigd", "idle streaming 100 Hz CPU, rigd recording a session"),
                       ("rigd_sub", "  the same with one attitude subscriber"),
                       ("rigd_sub10", "  the same, that subscriber at max_rate_hz 10"),
                       ("rigd_ws", "  the same with one dashboard WebSocket client"),
                       ("lib", "idle streaming 100 Hz CPU, rig libraries"),
                       ("py", "idle streaming 100 Hz CPU, python-can")):
        cpu = st.get(key, {}).get("cpu_pct")
        if cpu is not None or key in st:
            target = {"py": "baseline", "rigd_sub": "(reported)", "rigd_sub10": "(reported)",
                      "rigd_ws": "(reported)"}.get(
                key, f"<= {T['idle_cpu_pct']}")
            rows.append((f"{label}{best_of} (% of a core)",
                         fmt(cpu, "{:.2f}") + spread(st[key].get("cpu_rounds"), "{:.2f}"),
                         target,
                         "" if key in ("py", "rigd_sub", "rigd_sub10", "rigd_ws") else
                         verdict(None if cpu is None else cpu <= T["idle_cpu_pct"])))
    base = st.get("rigd", {}).get("cpu_pct")
    for key, label in (("rigd_sub", "API subscriber at 100 Hz"),
                       ("rigd_ws", "dashboard WebSocket client at 100 Hz"),
                       ("rigd_sub10", "API subscriber at max_rate_hz 10")):
        cpu = st.get(key, {}).get("cpu_pct")
        if cpu is None or base is None:
            continue
        each = cpu - base
        rows.append((f"CPU per connected client, {label} (% of a core)", f"{each:.2f}",
                     f"<= {T['client_cpu_pct']}", verdict(each <= T["client_cpu_pct"])))
    full, tenth = st.get("rigd_sub", {}).get("cpu_pct"), st.get("rigd_sub10", {}).get("cpu_pct")
    paired = (r.get("load") or {}).get("client_cost", {}).get("ratio") is not None
    if full is not None and tenth is not None and base is not None and not paired:
        # A client at max_rate_hz 10 gets a tenth of the notifications: it should cost a tenth.
        # Both are differences of best rounds, so noise of the host shows in the ratio first.
        cost_full, cost_tenth = full - base, tenth - base
        # A 10 Hz round below the round without a client: its cost is within the noise (0).
        ratio = max(0.0, cost_tenth) / cost_full if cost_full > 0 else None
        rows.append(("  cost of the 10 Hz client / the 100 Hz client",
                     fmt(ratio, "{:.2f}") + f" ({cost_tenth:.2f} / {cost_full:.2f}"
                     + (", below the noise" if cost_tenth <= 0 else "") + ")",
                     f"<= {T['rate_cost_ratio']}",
                     verdict(None if ratio is None else ratio <= T["rate_cost_ratio"])))
    fl = st.get("floor")
    floor_cpu = fl.get("cpu_pct") if fl else None
    if fl:
        wakes = fl.get("reads_per_s")
        each = (f", {wakes:.0f} wake-ups/s, {1e4 * floor_cpu / wakes:.0f} us each"
                if wakes and floor_cpu is not None else "")
        rows.append((f"  wake-up floor: a receiver that only recv()s{best_of} (% of a core)",
                     fmt(floor_cpu, "{:.2f}") + each, "(reported)", ""))
    # The same work: the rig libraries and the Python script both stream, decode, record and
    # capture; rigd also polls the table and the relay and feeds the watchdog.
    lib_cpu = st.get("lib", {}).get("cpu_pct")
    rigd_cpu = st.get("rigd", {}).get("cpu_pct")
    py_cpu = st.get("py", {}).get("cpu_pct")
    cr = py_cpu / lib_cpu if lib_cpu and py_cpu else None
    rows.append(("  CPU ratio python / rig libraries (same work)", fmt(cr, "{:.1f}x"),
                 f">= {T['ratio']:.0f}x", verdict(None if cr is None else cr >= T["ratio"])))
    best = py_cpu / floor_cpu if floor_cpu and py_cpu else None
    if best is not None:
        rows.append(("  CPU ratio python / floor (the most any receiver could reach here)",
                     fmt(best, "{:.1f}x"), "(reported)", ""))
    crd = py_cpu / rigd_cpu if rigd_cpu and py_cpu else None
    if crd is not None:
        rows.append(("  CPU ratio python / rigd (rigd also polls the table and relay)",
                     fmt(crd, "{:.1f}x"), "(reported)", ""))
    for key, label in (("rigd", "rigd"), ("lib", "rig libraries")):
        m = r.get("memory", {}).get(key)
        if m:
            pts = ", ".join(f"{p['capture_samples'] // 1000}k:{p['rss_kb'] / 1024:.1f}"
                            for p in m["points"] if p["rss_kb"])
            rows.append((f"RSS over capture length, {label} (samples:MiB)", pts, "flat",
                         verdict(m["flat"])))
    rows += load_bench.rows(r, T, fmt, verdict)
    for name, t in (r.get("micro") or {}).items():
        rows.append((f"micro {name}", f"{t / 1e3:.3f} us" if t >= 1e3 else f"{t:.0f} ns", "", ""))
    rows += scale_bench.rows(r.get("scale"))
    if r.get("streams_only"):  # only what was measured
        rows = [row for row in rows if not row[1].startswith(("n/a", "not measured"))]
    return rows


def print_table(rows, r):
    w0 = max(len(x[0]) for x in rows)
    w1 = max(len(x[1]) for x in rows)
    w2 = max(len(x[2]) for x in rows)
    m = r["machine"]
    print(f"rig benchmarks  {m['date']}  nproc {m['nproc']}  {m['cpu']}  "
          f"load {m['loadavg'][0]:.1f}  ({r['elapsed_s']:.0f} s)")
    print(f"{'figure':<{w0}}  {'measured':<{w1}}  {'target':<{w2}}  result")
    print("-" * (w0 + w1 + w2 + 12))
    for a, b, c, d in rows:
        print(f"{a:<{w0}}  {b:<{w1}}  {c:<{w2}}  {d}")


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--build", default=os.path.join(ROOT, "build-bench"))
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--quick", action="store_true", help="shorter runs (rougher figures)")
    ap.add_argument("--no-rigd", action="store_true", help="library harness only")
    ap.add_argument("--no-procedure", action="store_true", help="skip the full calibration")
    ap.add_argument("--keep", action="store_true", help="keep the temporary directory")
    ap.add_argument("--streams-only", action="store_true",
                    help="only rigd's 100 Hz streams: API and dashboard clients (a few minutes)")
    ap.add_argument("--rounds", type=int, help="rounds of each 100 Hz stream figure")
    ap.add_argument("--scale-only", action="store_true",
                    help="only the size rows: validation and plan against the number of steps, "
                         "a directory of 5,000 sessions (about 4 minutes)")
    ap.add_argument("--scale-session",
                    help="the finished session to copy into 5,000 (default: the full "
                         "calibration's, or one recorded for it)")
    ap.add_argument("--client-instructions", action="store_true",
                    help="only the cost of one attitude client at 100 Hz and at max_rate_hz 10, "
                         "in instructions: rigd under valgrind's callgrind (about 8 minutes)")
    ap.add_argument("--no-load", action="store_true",
                    help="skip rigd under load (heavy requests, idle memory, client cost)")
    ap.add_argument("--clients", default="api,api10,ws",
                    help="rigd's 100 Hz clients: api (socket), api10 (max_rate_hz 10), ws "
                         "(dashboard); e.g. --clients api for a daemon without a dashboard")
    args = ap.parse_args()

    b = Bench(args)
    started = time.monotonic()
    r = {"machine": machine(), "targets": TARGETS}
    quick = args.quick
    dur = 1.0 if quick else 2.0
    stream_s, window = (5, 3) if quick else (10, 7)
    lib_rates = [10000, 25000, 50000, 75000, 100000, 150000, 200000, 300000]
    py_rates = [2000, 5000, 10000, 20000, 40000, 60000, 80000, 100000, 150000, 200000, 300000]
    have_rigd = not args.no_rigd and os.path.exists(os.path.join(b.bin, "rigd"))
    tools = scale_bench.Tools(Rpc, cpu_ns, stop)
    try:
        if args.scale_only:
            r["streams_only"] = True  # (the table leaves out what was not measured)
            r["scale"] = scale_bench.run(b, args, tools, args.scale_session)
            raise StreamsOnly()
        if args.client_instructions:
            if not shutil.which("valgrind") or not shutil.which("callgrind_control"):
                raise SystemExit("--client-instructions counts with valgrind's callgrind: install "
                                 "valgrind (apt install valgrind)")
            r["streams_only"] = True
            sim = b.start_sim("cg")
            log("the cost of one attitude client in instructions (rigd under callgrind)")
            r["load"] = {"client_instructions": load_bench.client_instructions(b, sim)}
            stop(sim["proc"])
            raise StreamsOnly()
        if args.streams_only:
            rounds = args.rounds or (1 if quick else 3)
            r["streams_only"] = True
            r["ingest"], r["stream"], r["memory"] = {}, {}, {}
            sim = b.start_sim("rigd")
            rigd = b.start_rigd(sim, "rigd")
            log(f"streaming 100 Hz through rigd ({rounds} rounds: no client, API client, API "
                "client at 10 Hz, dashboard client)")
            r["stream"].update(b.stream_rigd_rounds(rigd, sim["can"], stream_s, window, rounds))
            if not args.no_load:
                log("the cost of one attitude client, paired windows (100 Hz, max_rate_hz 10)")
                r["load"] = {"client_cost": load_bench.client_cost(b, rigd, sim["can"])}
            stop(rigd["proc"])
            stop(sim["proc"])
            raise StreamsOnly()
        sim = b.start_sim("can")
        r["ingest"], r["stream"], r["memory"] = {}, {}, {}
        log("ingest: rig libraries")
        r["ingest"]["lib"] = b.sweep("cpp", sim["can"], lib_rates, dur)
        log("ingest: python-can")
        r["ingest"]["py"] = b.sweep("py", sim["can"], py_rates, dur)
        log("ingest capacity: each receiver fed as fast as it reads")
        r["capacity"] = {"lib": b.capacity("cpp", 1000000 if quick else 4000000),
                         "py": b.capacity("py", 250000 if quick else 1000000)}
        rounds = args.rounds or (1 if quick else 3)
        log(f"streaming 100 Hz: latency and CPU ({rounds} rounds of rig, python, floor)")
        r["stream"].update(b.stream_rounds(sim["can"], stream_s, window, rounds))
        mem_rate = max(4000, min(40000, r["ingest"]["lib"]["max_zero_loss_fps"] or 4000))
        log(f"memory over capture length at {mem_rate:.0f} frames/s")
        r["memory"]["lib"] = b.memory_cpp(sim["can"], mem_rate, 4 if quick else 10, 5)
        log("table control")
        r["table"] = b.table(sim)
        stop(sim["proc"])
        if have_rigd:
            sim = b.start_sim("rigd")
            rigd = b.start_rigd(sim, "rigd")
            log("ingest: rigd")
            r["ingest"]["rigd"] = b.rigd_sweep(rigd, sim["can"], lib_rates, dur)
            log(f"streaming 100 Hz through rigd ({rounds} rounds without, {rounds} with a "
                "subscriber)")
            r["stream"].update(b.stream_rigd_rounds(rigd, sim["can"], stream_s, window, rounds))
            if not args.no_load:
                log("the cost of one attitude client, paired windows (100 Hz, max_rate_hz 10)")
                r["load"] = {"client_cost": load_bench.client_cost(b, rigd, sim["can"])}
            rig_rate = max(4000, min(40000, r["ingest"]["rigd"]["max_zero_loss_fps"] or 4000))
            log(f"rigd memory over capture length at {rig_rate:.0f} frames/s")
            r["memory"]["rigd"] = b.memory_rigd(rigd, sim["can"], rig_rate,
                                                4 if quick else 10, 5)
            stop(rigd["proc"])
            stop(sim["proc"])
            if not args.no_procedure:
                log("full calibration through rigd (about 90 s on rig-sim)")
                sim = b.start_sim("proc")
                rigd = b.start_rigd(sim, "proc")
                r["procedure"] = b.procedure(rigd)
                stop(rigd["proc"])
                stop(sim["proc"])
            if not args.no_load:
                r.setdefault("load", {}).update(b.under_load())
            log("procedures and sessions at scale")
            r["scale"] = scale_bench.run(
                b, args, tools, args.scale_session or (r.get("procedure") or {}).get("session_dir"))
        else:
            r["procedure"] = {"reason": "not measured yet (no rigd built)"}
        log("microbenchmarks")
        r["micro"] = b.micro()
    except StreamsOnly:
        pass
    finally:
        b.cleanup()
    r["elapsed_s"] = time.monotonic() - started
    rows = build_table(r)
    r["table_rows"] = [list(x) for x in rows]
    if args.json:
        print(json.dumps(r))
    else:
        print_table(rows, r)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
