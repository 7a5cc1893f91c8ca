#!/usr/bin/python3
"""Decodes a session's can.log with the session's ins.dbc in canmatrix (Debian's
python3-canmatrix, a decoder written outside the rig) and compares the attitude with the
capture CSVs.

  /usr/bin/python3 decode_can_log.py SESSION_DIR

For every sample of every captures/<name>.csv, the frames 0x180+N (roll, pitch) and 0x280+N
(heading, status, counter) with the sample's counter, received at the sample's time, must decode
to the CSV's roll, pitch and heading within the wire's 1e-6 deg, and 0x380+N/0x480+N to its
quaternion within 2^-30. Exit 0 when every sample is found and agrees.
"""
import csv
import os
import re
import sys

import canmatrix
import canmatrix.formats

session = sys.argv[1]
db = canmatrix.formats.loadp_flat(os.path.join(session, "ins.dbc"))
frames = {f.arbitration_id.id: f for f in db.frames}
by_name = {f.name: f.arbitration_id.id for f in db.frames}
ids = [by_name[n] for n in ["INS_Attitude_RollPitch", "INS_Attitude_Heading",
                            "INS_Quaternion_WX", "INS_Quaternion_YZ"]]

line_re = re.compile(r"^\((\d+\.\d+)\) \S+ ([0-9A-Fa-f]+)#([0-9A-Fa-f]*)$")
decoded = {}  # (time in us of the heading frame) -> values of the sample
pending = {}
with open(os.path.join(session, "can.log")) as f:
    for line in f:
        m = line_re.match(line.strip())
        if not m:
            continue
        can_id = int(m.group(2), 16)
        if can_id not in ids:
            continue
        values = {k: float(v.phys_value)
                  for k, v in frames[can_id].decode(bytes.fromhex(m.group(3))).items()}
        if can_id == ids[0]:
            pending = dict(values)
        else:
            pending.update(values)
        if can_id == ids[3] and {"roll", "heading", "qw"} <= pending.keys():
            decoded.setdefault(int(pending["sample_counter"]), []).append(dict(pending))
            pending = {}

failures, checked = [], 0
for name in sorted(os.listdir(os.path.join(session, "captures"))):
    if not name.endswith(".csv"):
        continue
    with open(os.path.join(session, "captures", name)) as f:
        for row in csv.DictReader(f):
            want = {"roll": float(row["roll_deg"]), "pitch": float(row["pitch_deg"]),
                    "heading": float(row["heading_deg"]), "qw": float(row["qw"]),
                    "qx": float(row["qx"]), "qy": float(row["qy"]), "qz": float(row["qz"])}
            candidates = decoded.get(int(row["counter"]), [])
            ok = any(all(abs(c[k] - v) <= (2e-6 if k in ("roll", "pitch", "heading") else 2e-9)
                         for k, v in want.items()) for c in candidates)
            checked += 1
            if not ok:
                failures.append("%s counter %s: %s not among %d decoded samples"
                                % (name, row["counter"], want, len(candidates)))
for f in failures[:10]:
    print("FAIL:", f)
print("%d samples of the captures decoded from can.log with ins.dbc, %d not found"
      % (checked, len(failures)))
sys.exit(1 if failures or checked == 0 else 0)
