name: bench-record
description: >
  Benchmark only (scripts/bench): one capture of whatever the INS streams, with the session
  recording the raw CAN traffic, so rigd receives, decodes, publishes and records the stream of
  rig-bench-blaster. No motion, no power switching.
parameters:
  duration_s: {default: 2, type: number, unit: s, min: 0.1, max: 600}
main:
  # The blaster's roll is its sample index in micro-degrees: a 2 s capture at 200,000 frames/s
  # spans 0.1 deg of roll, beyond the default spread limit, which would fail the run for a
  # reason that is not a lost frame.
  - capture: {name: ingest, duration_s: "${duration_s}", max_spread_deg: 90}
