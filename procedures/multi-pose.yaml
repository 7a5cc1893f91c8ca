name: multi-pose
description: >
  Multi-pose least-squares estimation (docs/methods.md section 4): gravity seen along +-z, +-x and
  +-y of the housing (roll 0/180, pitch +-90, roll +-90) plus level poses at more headings. The
  estimator solves for the misalignment with the accelerometer bias and the table's base tilt,
  and needs no north reference.
parameters:
  capture_s: {default: 4, type: number, unit: s, min: 0.5, max: 600}
  align_timeout_s: {default: 120, type: number, unit: s}
  settle_spread_deg: {default: 0.01, type: number, unit: deg}
  max_spread_deg: {default: 0.05, type: number, unit: deg}
  headings: {default: [90, 180], type: list, unit: deg, description: extra level headings}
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
  - station: {name: level, pose: {roll: 0, pitch: 0, heading: 0}}
  - repeat:
      over: {heading: "${headings}"}
      steps:
        - station: {name: "level_h${heading}", pose: {roll: 0, pitch: 0, heading: "${heading}"}}
  - station: {name: x_up, axes: {inner: 0, middle: 90, outer: 0}}
  - station: {name: x_down, axes: {inner: 0, middle: -90, outer: 0}}
  - station: {name: roll_m90, pose: {roll: -90, pitch: 0, heading: 0}}
  - station: {name: roll_p90, pose: {roll: 90, pitch: 0, heading: 0}}
  - station: {name: roll180, pose: {roll: 180, pitch: 0, heading: 0}}
  - estimate: {name: multipose, captures: [level, level_h90, level_h180, x_up, x_down, roll_m90, roll_p90, roll180]}
  - report: {final: multipose}
teardown:
  - power: {on: false}
