name: method1-rate-table
description: >
  Method 1 (docs/methods.md section 3): the table puts the housing at the known pose roll = 180,
  pitch = 0, heading = 0 (C_box^N = diag(1, -1, -1)); the INS, aligned there, reports C_b^N;
  m = Euler321((C_b^N)^T C_box^N). All three axes; the table's survey enters 1:1.
parameters:
  capture_s: {default: 4, type: number, unit: s, min: 0.5, max: 600, description: averaging time of the capture}
  align_timeout_s: {default: 120, type: number, unit: s, description: until the INS has aligned after a move}
  settle_spread_deg: {default: 0.01, type: number, unit: deg, description: steadiness required before the capture}
  max_spread_deg: {default: 0.05, type: number, unit: deg, description: largest deviation of a sample from the capture mean}
defaults:
  wait_ins: {until: aligned, timeout_s: "${align_timeout_s}"}
  settle: {spread_deg: "${settle_spread_deg}", window_s: 0.5, timeout_s: 30}
  capture: {duration_s: "${capture_s}", max_spread_deg: "${max_spread_deg}"}
setup:
  - drives: {on: true}
  - power: {on: true}
  - wait_ins: {until: booted, timeout_s: 30}
  # Measure the raw sensor: store the neutral set and re-power (the previous set is kept in the
  # record, upload.previous, for ins.restore).
  - upload: {disable: true, off_s: 1, boot_timeout_s: 30}
main:
  - station: {name: roll180, pose: {roll: 180, pitch: 0, heading: 0}}
  - compute: {method: rate-table, name: m1, capture: roll180}
  - report: {final: m1}
teardown:
  - power: {on: false}
