name: full-calibration
description: >
  The full calibration of one INS: power on, then eight static poses (level at heading 0 and
  180, standing x up at outer 0 and 180, x down, roll -90, +90 and 180) ordered to keep the
  moves short. Methods 1-4 and the multi-pose estimate are computed; the upload takes the best
  of them (upload: {from: best}: the smallest uncertainty among the results with all three
  axes, which must agree with every other result; on rig-sim the multi-pose estimate, which
  separates the accelerometer bias that method 1 reads as misalignment). The upload
  writes, reads back, stores, re-powers the INS and checks the active set and its CRC; then the
  compensated attitude is verified at roll 180 and level at heading 90. About 90 s on rig-sim.
parameters:
  capture_s: {default: 3, type: number, unit: s, min: 0.5, max: 600, description: averaging time of each capture}
  speed_dps: {default: 60, type: number, unit: deg/s, min: 1, max: 60, description: move speed}
  accel_dps2: {default: 60, type: number, unit: deg/s^2, min: 1, max: 60, description: move acceleration}
  align_timeout_s: {default: 120, type: number, unit: s, description: until the INS has aligned after a move or a re-power}
  settle_spread_deg: {default: 0.01, type: number, unit: deg, description: steadiness required before a capture}
  max_spread_deg: {default: 0.05, type: number, unit: deg, description: largest deviation of a sample from its capture mean}
  off_s: {default: 1, type: number, unit: s, min: 0.1, max: 60, description: power-off time of the re-power after the store}
  level_tolerance_deg: {default: 0.03, type: number, unit: deg, min: 0.0001, max: 1, description: "verification tolerance, roll and pitch"}
  yaw_tolerance_deg: {default: 0.2, type: number, unit: deg, min: 0.0001, max: 2, description: "verification tolerance, yaw"}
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
  - capture: {name: h0, duration_s: "${capture_s}", max_spread_deg: "${max_spread_deg}"}
  - move: {pose: {roll: 0, pitch: 0, heading: 180}, speed_dps: "${speed_dps}", accel_dps2: "${accel_dps2}"}
  - wait_ins: {until: aligned, timeout_s: "${align_timeout_s}"}
  - settle: {spread_deg: "${settle_spread_deg}", window_s: 0.5, timeout_s: 30}
  - capture: {name: h180, duration_s: "${capture_s}", max_spread_deg: "${max_spread_deg}"}
  - move: {axes: {inner: 0, middle: 90, outer: 180}, speed_dps: "${speed_dps}", accel_dps2: "${accel_dps2}"}
  - wait_ins: {until: aligned, timeout_s: "${align_timeout_s}"}
  - settle: {spread_deg: "${settle_spread_deg}", window_s: 0.5, timeout_s: 30}
  - capture: {name: standing180, duration_s: "${capture_s}", max_spread_deg: "${max_spread_deg}"}
  - move: {axes: {inner: 0, middle: 90, outer: 0}, speed_dps: "${speed_dps}", accel_dps2: "${accel_dps2}"}
  - wait_ins: {until: aligned, timeout_s: "${align_timeout_s}"}
  - settle: {spread_deg: "${settle_spread_deg}", window_s: 0.5, timeout_s: 30}
  - capture: {name: standing0, duration_s: "${capture_s}", max_spread_deg: "${max_spread_deg}"}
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
  - compute: {method: rate-table, name: m1, capture: roll180}
  - compute: {method: level-reversal, name: m2, before: h0, after: h180}
  - compute: {method: standing-reversal, name: m3, before: standing0, after: standing180, x_up: true}
  - compute: {method: roll-reversal, name: m4, before: h0, after: roll180}
  - estimate: {name: multipose, captures: [h0, h180, standing180, standing0, x_down, roll_m90, roll_p90, roll180]}
  - upload: {from: best, off_s: "${off_s}", boot_timeout_s: 30}
  - wait_ins: {until: aligned, timeout_s: "${align_timeout_s}"}
  - settle: {spread_deg: "${settle_spread_deg}", window_s: 0.5, timeout_s: 30}
  - capture: {name: verify_roll180, duration_s: "${capture_s}", max_spread_deg: "${max_spread_deg}"}
  - verify: {name: roll180, capture: verify_roll180, tolerance_deg: {roll: "${level_tolerance_deg}", pitch: "${level_tolerance_deg}", yaw: "${yaw_tolerance_deg}"}}
  - move: {pose: {roll: 0, pitch: 0, heading: 90}, speed_dps: "${speed_dps}", accel_dps2: "${accel_dps2}"}
  - wait_ins: {until: aligned, timeout_s: "${align_timeout_s}"}
  - settle: {spread_deg: "${settle_spread_deg}", window_s: 0.5, timeout_s: 30}
  - capture: {name: verify_level_h90, duration_s: "${capture_s}", max_spread_deg: "${max_spread_deg}"}
  - verify: {name: level_h90, capture: verify_level_h90, tolerance_deg: {roll: "${level_tolerance_deg}", pitch: "${level_tolerance_deg}", yaw: "${yaw_tolerance_deg}"}}
  - report: {compare: [m1, m2, m3, m4, multipose], final: best}
teardown:
  - power: {on: false}
