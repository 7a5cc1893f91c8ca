#!/usr/bin/python3
"""Stock-client interop check: python-can's socketcand interface joins the rig's virtual bus.

Usage: python_can_peer.py HOST PORT
Prints "joined" once the handshake is done, sends one frame (id 0x321, data 01 02 03), then waits
up to 10 s for a frame with id 0x190 and prints "got 190 <hex data>". Exit 0 on success, 1 on
timeout, 2 on any error. Runs under /usr/bin/python3 (Debian's python3-can).
"""
import sys
import time

import can


def main():
    host, port = sys.argv[1], int(sys.argv[2])
    bus = can.Bus(interface="socketcand", channel="vcan0", host=host, port=port)
    try:
        print("joined", flush=True)
        bus.send(can.Message(arbitration_id=0x321, data=[1, 2, 3], is_extended_id=False))
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            msg = bus.recv(timeout=0.2)
            if msg is not None and msg.arbitration_id == 0x190:
                print("got 190 " + msg.data.hex(), flush=True)
                return 0
        print("timeout waiting for 0x190", flush=True)
        return 1
    finally:
        bus.shutdown()


if __name__ == "__main__":
    try:
        sys.exit(main())
    except Exception as exc:  # report, do not hang
        print(f"error {type(exc).__name__}: {exc}", flush=True)
        sys.exit(2)
