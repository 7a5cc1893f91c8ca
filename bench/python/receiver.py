#!/usr/bin/python3
"""The Python baseline of rig-bench-receiver: the way a lab script reads the INS today.

python-can's socketcand interface joins the bus, every frame is recorded in a candump -L log
(can.CanutilsLogWriter), the four attitude frames of docs/icd.md §B are decoded with struct into a
sample, the sample counter is checked, and each sample is added to a capture (the 4x4 sum of q q^T of the
eigenvector mean). Prints "ready" once joined, then, when done (--expect samples, --idle-ms of
silence after the first sample, --max-s, or SIGTERM), one JSON line with the same keys as
rig-bench-receiver (cpu_s: user + system time from "ready" to the end, every thread). Samples
come from rig-bench-blaster (roll = sample index in micro-degrees).

Usage: receiver.py --port PORT [--host H] [--log FILE] [--expect N] [--idle-ms MS] [--max-s S]
Runs under /usr/bin/python3 (Debian's python3-can 4.1).
"""
import argparse
import json
import logging
import resource
import signal
import struct
import time

import can

NODE = 0x10


def rss_kb():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return -1


def cpu_seconds():
    u = resource.getrusage(resource.RUSAGE_SELF)
    return u.ru_utime + u.ru_stime


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--bus", default="vcan0")
    ap.add_argument("--log", default="/tmp/rig-bench-py-can.log")
    ap.add_argument("--expect", type=int, default=0)
    ap.add_argument("--idle-ms", type=int, default=1000)
    ap.add_argument("--max-s", type=float, default=60.0)
    args = ap.parse_args()

    # python-can 4.1's socketcand interface logs every element it buffers (debug) and the space
    # after each frame (a warning); a lab script silences that, and so do we.
    logging.getLogger("can").setLevel(logging.ERROR)
    stop = [False]
    signal.signal(signal.SIGTERM, lambda *_: stop.__setitem__(0, True))
    signal.signal(signal.SIGINT, lambda *_: stop.__setitem__(0, True))

    bus = can.Bus(interface="socketcand", channel=args.bus, host=args.host, port=args.port)
    log = can.CanutilsLogWriter(args.log, channel=args.bus)
    cpu_at_ready = cpu_seconds()
    print("ready", flush=True)

    ids = (0x180 + NODE, 0x280 + NODE, 0x380 + NODE, 0x480 + NODE)
    expected = 0
    part = {}
    samples = index_gaps = out_of_order = counter_gaps = dropped = rx_frames = 0
    previous_counter = None
    next_index = 0
    m = [0.0] * 10  # upper triangle of sum q q^T
    t_first = t_last = 0
    started = time.monotonic()
    last_sample = started
    while not stop[0]:
        now = time.monotonic()
        if args.expect and samples >= args.expect:
            break
        if samples and now - last_sample > args.idle_ms / 1000.0:
            break
        if now - started > args.max_s:
            break
        msg = bus.recv(timeout=0.05)
        if msg is None:
            continue
        rx_frames += 1
        log.on_message_received(msg)
        try:
            k = ids.index(msg.arbitration_id)
        except ValueError:
            continue
        if msg.dlc != 8:
            dropped += 1
            expected = 0
            continue
        if k == 0:
            if expected != 0:
                dropped += 1
            part = {"rp": struct.unpack_from("<ii", msg.data)}
            expected = 1
            continue
        if k != expected:
            if expected != 0:
                dropped += 1
            expected = 0
            continue
        if k == 1:
            heading, status, counter = struct.unpack_from("<iBB", msg.data)
            part["hs"] = (heading, status, counter)
            expected = 2
        elif k == 2:
            part["wx"] = struct.unpack_from("<ii", msg.data)
            expected = 3
        else:
            qy, qz = struct.unpack_from("<ii", msg.data)
            qw, qx = part["wx"]
            s = 1.0 / (1 << 30)
            q = (qw * s, qx * s, qy * s, qz * s)
            norm = (q[0] ** 2 + q[1] ** 2 + q[2] ** 2 + q[3] ** 2) ** 0.5
            expected = 0
            if abs(norm - 1.0) > 1e-3:
                dropped += 1
                continue
            q = tuple(c / norm for c in q)
            roll, pitch = part["rp"]
            heading, status, counter = part["hs"]
            if previous_counter is not None:
                gap = (counter - previous_counter - 1) % 256
                if counter != previous_counter:
                    counter_gaps += gap
            previous_counter = counter
            index = roll  # micro-degrees = sample index
            if index > next_index:
                index_gaps += index - next_index
            elif index < next_index:
                out_of_order += 1
            next_index = index + 1
            i = 0
            for a in range(4):
                for b in range(a, 4):
                    m[i] += q[a] * q[b]
                    i += 1
            now_ns = time.monotonic_ns()
            if samples == 0:
                t_first = now_ns
            t_last = now_ns
            samples += 1
            last_sample = time.monotonic()
    cpu_s = cpu_seconds() - cpu_at_ready
    log.stop()
    bus.shutdown()
    print(json.dumps({
        "samples": samples, "index_gaps": index_gaps, "out_of_order": out_of_order,
        "counter_gaps": counter_gaps, "dropped": dropped, "rx_frames": rx_frames,
        "recorded_frames": rx_frames, "log_ok": True, "capture_samples": samples,
        "t_first_ns": t_first, "t_last_ns": t_last, "rss_kb": rss_kb(),
        "cpu_s": cpu_s,
    }), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
