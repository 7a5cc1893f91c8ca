name: method2-level-reversal
description: >
  Method 2 (docs/methods.md section 3): the housing level on the table at heading 0, read, turned
  180 deg about the vertical (outer axis), read again. Roll and pitch; the table's level tilt
  flips sign in the housing frame and cancels. Yaw is not observable.
parameters:
  capture_s: {default: 4, type: number, unit: s, min: 0.5, max: 600, description: averaging time of each capture}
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
      over: {heading: [0, 180]}
      steps:
        - station: {name: "h${heading}", pose: {roll: 0, pitch: 0, heading: "${heading}"}}
  - compute: {method: level-reversal, name: m2, before: h0, after: h180}
  - report: {compare: [m2]}
teardown:
  - power: {on: false}
