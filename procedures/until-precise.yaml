name: until-precise
description: >
  Method 2 (level reversal: roll and pitch) with captures that run until their mean is precise
  enough instead of for a fixed time: each capture ends once the standard error of its mean
  (batch means, docs/methods.md) is at most sigma_deg on every axis, after at least min_capture_s,
  and fails at max_capture_s with the sigma it reached (then raise max_capture_s, or look for
  what shakes the rig). On rig-sim (0.002 deg heading noise at 100 Hz) a capture takes about 4 s.
parameters:
  sigma_deg: {default: 0.0001, type: number, unit: deg, min: 0.000001, max: 1, description: standard error of each capture's mean to reach on every axis}
  max_capture_s: {default: 30, type: number, unit: s, min: 1, max: 600, description: the longest a capture may take (it fails then)}
  min_capture_s: {default: 2, type: number, unit: s, min: 0, max: 600, description: the shortest a capture may take}
  align_timeout_s: {default: 120, type: number, unit: s}
  settle_spread_deg: {default: 0.01, type: number, unit: deg}
  max_spread_deg: {default: 0.05, type: number, unit: deg}
defaults:
  wait_ins: {until: aligned, timeout_s: "${align_timeout_s}"}
  settle: {spread_deg: "${settle_spread_deg}", window_s: 0.5, timeout_s: 30}
  capture: {until_sigma_deg: "${sigma_deg}", max_s: "${max_capture_s}", min_s: "${min_capture_s}", max_spread_deg: "${max_spread_deg}"}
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
