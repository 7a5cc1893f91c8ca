name: bench-record
description: >
  Benchmark only (scripts/bench): one capture of whatever the INS streams, with the session
  recording the raw CAN traffic, so rigd receives, decodes, publishes and records the stream of
  rig-bench-blaster. No motion, no power switching.
parameters:
  duration_s: {default: 2, type: number, unit: s, min: 0.1, max: 600}
main:
  - capture: {name: ingest, duration_s: "${duration_s}"}
