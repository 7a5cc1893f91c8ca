name: method3-standing-reversal
description: >
  Method 3 (docs/methods.md section 3): the housing standing with its x axis up (middle axis at 90),
  read, turned 180 deg about the vertical (outer axis 0 -> 180), read again. Yaw from the
  elevation of the sensor y axis; the table's fixture holds the mounting face.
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
      over: {outer: [0, 180]}
      steps:
        - station: {name: "standing${outer}", axes: {inner: 0, middle: 90, outer: "${outer}"}}
  - compute: {method: standing-reversal, name: m3, before: standing0, after: standing180, x_up: true}
  - report: {compare: [m3]}
teardown:
  - power: {on: false}
