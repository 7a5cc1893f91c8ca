#!/usr/bin/python3
"""The Python baseline of rig-bench-table: pymodbus polling the rate table of docs/icd.md §A.

Status poll = what ModbusRateTable::read_status reads: input registers 0..51 (three axis blocks
and the globals) and discrete inputs 0..4, floats decoded (abcd). Command = a hold block for the
inner axis (registers 100..107 in one FC16 with a new seq), then input registers 6..7 read until
ack_seq equals the seq (the first read normally sees it: the controller latches before replying).
Prints one JSON line with the same keys as rig-bench-table.

Usage: table_poll.py --port PORT [--host H] [--poll-s S] [--commands N]
Runs under /usr/bin/python3 (Debian's python3-pymodbus 3.0).
"""
import argparse
import json
import struct
import time

from pymodbus.client import ModbusTcpClient

UNIT = 1


def percentile(values, p):
    if not values:
        return 0.0
    v = sorted(values)
    return v[min(len(v) - 1, int(p * (len(v) - 1) + 0.5))]


def read_status(client):
    regs = client.read_input_registers(0, 52, slave=UNIT)
    bits = client.read_discrete_inputs(0, 5, slave=UNIT)
    if regs.isError() or bits.isError():
        return None
    r = regs.registers
    axes = []
    for k in range(3):
        base = 16 * k
        pos = struct.unpack(">f", struct.pack(">HH", r[base], r[base + 1]))[0]
        rate = struct.unpack(">f", struct.pack(">HH", r[base + 2], r[base + 3]))[0]
        axes.append((pos, rate, r[base + 4], r[base + 5], r[base + 6], r[base + 7]))
    return axes, bits.bits[:5]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--poll-s", type=float, default=2.0)
    ap.add_argument("--commands", type=int, default=300)
    args = ap.parse_args()

    client = ModbusTcpClient(args.host, port=args.port, timeout=1)
    if not client.connect():
        print(json.dumps({"error": "cannot connect"}), flush=True)
        return 1
    polls = poll_errors = 0
    t0 = time.monotonic()
    end = t0 + args.poll_s
    while time.monotonic() < end:
        if read_status(client) is None:
            poll_errors += 1
        else:
            polls += 1
    polled = time.monotonic() - t0

    status = read_status(client)
    seq = status[0][0][4] if status else 0
    ack_ms = []
    command_errors = 0
    deadline = time.monotonic() + 30
    for _ in range(args.commands):
        if time.monotonic() > deadline:
            break
        seq = (seq + 1) & 0xFFFF
        block = [0] + list(struct.unpack(">HH", struct.pack(">f", 0.0))) * 3 + [seq]
        start = time.monotonic()
        w = client.write_registers(100, block, slave=UNIT)
        acked = False
        while not w.isError() and time.monotonic() - start < 0.5:
            r = client.read_input_registers(6, 2, slave=UNIT)
            if not r.isError() and r.registers[0] == seq:
                acked = r.registers[1] == 0
                break
            time.sleep(0.002)
        if acked:
            ack_ms.append((time.monotonic() - start) * 1e3)
        else:
            command_errors += 1
    client.close()
    print(json.dumps({
        "polls": polls, "poll_errors": poll_errors, "poll_s": round(polled, 3),
        "polls_per_s": round(polls / polled, 1), "commands": len(ack_ms),
        "command_errors": command_errors, "ack_p50_ms": round(percentile(ack_ms, 0.5), 3),
        "ack_p99_ms": round(percentile(ack_ms, 0.99), 3),
        "ack_max_ms": round(max(ack_ms) if ack_ms else 0.0, 3),
    }), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
