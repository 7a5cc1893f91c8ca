name: multi-pose
description: >
  Multi-pose least-squares estimation (docs/methods.md section 4): gravity seen along +-z, +-x and
  +-y of the housing (roll 0/180, pitch +-90, roll +-90) plus level poses at more headings. The
  estimator solves for the misalignment with the accelerometer bias and the table's base tilt,
  and needs no north reference.
parameters:
  capture_s: {default: 4, type: number, unit: s, min: 0.5, max: 600}
  speed_dps: {default: 45, type: number, unit: deg/s, min: 1, max: 60}
  accel_dps2: {default: 45, type: number, unit: deg/s^2, min: 1, max: 60}
  align_timeout_s: {default: 120, type: number, unit: s}
  settle_spread_deg: {default: 0.01, type: number, unit: deg}
  max_spread_deg: {default: 0.05, type: number, unit: deg}
  headings: {default: [90, 180], type: list, unit: deg, description: extra level headings}
setup:
  - drives: {on: true}
  - power: {on: true}
  - wait_ins: {until: booted, timeout_s: 30}
  # Measure the raw sensor: store the neutral set and re-power (the previous set is kept in the
  # record, upload.previous, for ins.restore).
  - upload: {disable: true, off_s: 1, boot_timeout_s: 30}
main:
  - move: {pose: {roll: 0, pitch: 0, heading: 0}, speed_dps: "${speed_dps}", accel_dps2: "${accel_dps2}"}
  - wait_ins: {until: aligned, timeout_s: "${align_timeout_s}"}
  - settle: {spread_deg: "${settle_spread_deg}", window_s: 0.5, timeout_s: 30}
  - capture: {name: level, duration_s: "${capture_s}", max_spread_deg: "${max_spread_deg}"}
  - repeat:
      over: {heading: "${headings}"}
      steps:
        - move: {pose: {roll: 0, pitch: 0, heading: "${heading}"}, speed_dps: "${speed_dps}", accel_dps2: "${accel_dps2}"}
        - wait_ins: {until: aligned, timeout_s: "${align_timeout_s}"}
        - settle: {spread_deg: "${settle_spread_deg}", window_s: 0.5, timeout_s: 30}
        - capture: {name: "level_h${heading}", duration_s: "${capture_s}", max_spread_deg: "${max_spread_deg}"}
  - move: {axes: {inner: 0, middle: 90, outer: 0}, speed_dps: "${speed_dps}", accel_dps2: "${accel_dps2}"}
  - wait_ins: {until: aligned, timeout_s: "${align_timeout_s}"}
  - settle: {spread_deg: "${settle_spread_deg}", window_s: 0.5, timeout_s: 30}
  - capture: {name: x_up, duration_s: "${capture_s}", max_spread_deg: "${max_spread_deg}"}
  - move: {axes: {inner: 0, middle: -90, outer: 0}, speed_dps: "${speed_dps}", accel_dps2: "${accel_dps2}"}
  - wait_ins: {until: aligned, timeout_s: "${align_timeout_s}"}
  - settle: {spread_deg: "${settle_spread_deg}", window_s: 0.5, timeout_s: 30}
  - capture: {name: x_down, duration_s: "${capture_s}", max_spread_deg: "${max_spread_deg}"}
  - move: {pose: {roll: -90, pitch: 0, heading: 0}, speed_dps: "${speed_dps}", accel_dps2: "${accel_dps2}"}
  - wait_ins: {until: aligned, timeout_s: "${align_timeout_s}"}
  - settle: {spread_deg: "${settle_spread_deg}", window_s: 0.5, timeout_s: 30}
  - capture: {name: roll_m90, duration_s: "${capture_s}", max_spread_deg: "${max_spread_deg}"}
  - move: {pose: {roll: 90, pitch: 0, heading: 0}, speed_dps: "${speed_dps}", accel_dps2: "${accel_dps2}"}
  - wait_ins: {until: aligned, timeout_s: "${align_timeout_s}"}
  - settle: {spread_deg: "${settle_spread_deg}", window_s: 0.5, timeout_s: 30}
  - capture: {name: roll_p90, duration_s: "${capture_s}", max_spread_deg: "${max_spread_deg}"}
  - move: {pose: {roll: 180, pitch: 0, heading: 0}, speed_dps: "${speed_dps}", accel_dps2: "${accel_dps2}"}
  - wait_ins: {until: aligned, timeout_s: "${align_timeout_s}"}
  - settle: {spread_deg: "${settle_spread_deg}", window_s: 0.5, timeout_s: 30}
  - capture: {name: roll180, duration_s: "${capture_s}", max_spread_deg: "${max_spread_deg}"}
  - estimate: {name: multipose, captures: [level, level_h90, level_h180, x_up, x_down, roll_m90, roll_p90, roll180]}
  - report: {final: multipose}
teardown:
  - power: {on: false}
