name: full-calibration
description: >
  The full calibration of one INS: power on, then eight static stations (level at heading 0 and
  180, standing x up at outer 180 and 0, x down, roll -90, +90 and 180) ordered to keep the
  moves short. Methods 1-4 and the multi-pose estimate are computed; the upload takes the best
  of them (upload: {from: best}: the smallest uncertainty among the results with all three
  axes, which must agree with every other result; on rig-sim the multi-pose estimate, which
  separates the accelerometer bias that method 1 reads as misalignment). Method 1 stays the
  reference of the comparison table. The upload writes, reads back, stores, re-powers the INS
  and checks the active set and its CRC; then the compensated attitude is verified at roll 180
  and level at heading 90. Moves run at the rig's configured speed and acceleration (table.move
  in its configuration). About 90 s on rig-sim.
parameters:
  capture_s: {default: 3, type: number, unit: s, min: 0.5, max: 600, description: averaging time of each capture}
  align_timeout_s: {default: 120, type: number, unit: s, description: until the INS has aligned after a move or a re-power}
  settle_spread_deg: {default: 0.01, type: number, unit: deg, description: steadiness required before a capture}
  max_spread_deg: {default: 0.05, type: number, unit: deg, description: largest deviation of a sample from its capture mean}
  off_s: {default: 1, type: number, unit: s, min: 0.1, max: 60, description: power-off time of the re-power after the store}
  level_tolerance_deg: {default: 0.03, type: number, unit: deg, min: 0.0001, max: 1, description: "verification tolerance, roll and pitch"}
  yaw_tolerance_deg: {default: 0.2, type: number, unit: deg, min: 0.0001, max: 2, description: "verification tolerance, yaw"}
defaults:
  wait_ins: {until: aligned, timeout_s: "${align_timeout_s}"}
  settle: {spread_deg: "${settle_spread_deg}", window_s: 0.5, timeout_s: 30}
  capture: {duration_s: "${capture_s}", max_spread_deg: "${max_spread_deg}"}
  verify: {tolerance_deg: {roll: "${level_tolerance_deg}", pitch: "${level_tolerance_deg}", yaw: "${yaw_tolerance_deg}"}}
setup:
  - drives: {on: true}
  - power: {on: true}
  - wait_ins: {until: booted, timeout_s: 30}
  # Measure the raw sensor: store the neutral set and re-power (the previous set is kept in the
  # record, upload.previous, for ins.restore).
  - upload: {disable: true, off_s: 1, boot_timeout_s: 30}
main:
  - station: {name: h0, pose: {roll: 0, pitch: 0, heading: 0}}
  - station: {name: h180, pose: {roll: 0, pitch: 0, heading: 180}}
  - station: {name: standing180, axes: {inner: 0, middle: 90, outer: 180}}
  - station: {name: standing0, axes: {inner: 0, middle: 90, outer: 0}}
  - station: {name: x_down, axes: {inner: 0, middle: -90, outer: 0}}
  - station: {name: roll_m90, pose: {roll: -90, pitch: 0, heading: 0}}
  - station: {name: roll_p90, pose: {roll: 90, pitch: 0, heading: 0}}
  - station: {name: roll180, pose: {roll: 180, pitch: 0, heading: 0}}
  - compute: {method: rate-table, name: m1, capture: roll180}
  - compute: {method: level-reversal, name: m2, before: h0, after: h180}
  - compute: {method: standing-reversal, name: m3, before: standing0, after: standing180, x_up: true}
  - compute: {method: roll-reversal, name: m4, before: h0, after: roll180}
  - estimate: {name: multipose, captures: [h0, h180, standing180, standing0, x_down, roll_m90, roll_p90, roll180]}
  - upload: {from: best, off_s: "${off_s}", boot_timeout_s: 30}
  - station: {name: verify_roll180}            # still at roll 180: wait for alignment, settle, capture
  - verify: {name: roll180, capture: verify_roll180}
  - station: {name: verify_level_h90, pose: {roll: 0, pitch: 0, heading: 90}}
  - verify: {name: level_h90, capture: verify_level_h90}
  - report: {compare: [m1, m2, m3, m4, multipose], final: best}
teardown:
  - power: {on: false}
