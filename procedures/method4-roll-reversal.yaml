name: method4-roll-reversal
description: >
  Method 4 (docs/methods.md section 3): the housing on the table's inner (roll) axis, read at inner 0,
  rolled 180 deg about its own x axis, read again. Pitch and yaw; roll is not observable.
parameters:
  capture_s: {default: 4, type: number, unit: s, min: 0.5, max: 600}
  align_timeout_s: {default: 120, type: number, unit: s}
  settle_spread_deg: {default: 0.01, type: number, unit: deg}
  max_spread_deg: {default: 0.05, type: number, unit: deg}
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
  - repeat:
      over: {inner: [0, 180]}
      steps:
        - station: {name: "inner${inner}", axes: {inner: "${inner}", middle: 0, outer: 0}}
  - compute: {method: roll-reversal, name: m4, before: inner0, after: inner180}
  - report: {compare: [m4]}
teardown:
  - power: {on: false}
