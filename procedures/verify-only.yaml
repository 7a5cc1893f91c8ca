name: verify-only
description: >
  Verification of an INS already compensated (docs/methods.md section 7): at known table poses the
  compensated attitude C_out^N must match the housing pose C_box^N within the tolerances;
  residual = Euler321((C_box^N)^T C_out^N) per housing axis. Nothing is written to the INS.
parameters:
  capture_s: {default: 4, type: number, unit: s, min: 0.5, max: 600}
  align_timeout_s: {default: 120, type: number, unit: s}
  settle_spread_deg: {default: 0.01, type: number, unit: deg}
  max_spread_deg: {default: 0.05, type: number, unit: deg}
  level_tolerance_deg: {default: 0.03, type: number, unit: deg, min: 0.0001, max: 1, description: roll and pitch residual allowed}
  yaw_tolerance_deg: {default: 0.2, type: number, unit: deg, min: 0.0001, max: 2, description: yaw residual allowed}
defaults:
  wait_ins: {until: aligned, timeout_s: "${align_timeout_s}"}
  settle: {spread_deg: "${settle_spread_deg}", window_s: 0.5, timeout_s: 30}
  capture: {duration_s: "${capture_s}", max_spread_deg: "${max_spread_deg}"}
  verify: {tolerance_deg: {roll: "${level_tolerance_deg}", pitch: "${level_tolerance_deg}", yaw: "${yaw_tolerance_deg}"}}
setup:
  - drives: {on: true}
  - power: {on: true}
  - wait_ins: {until: booted, timeout_s: 30}
main:
  - station: {name: verify_level_h90, pose: {roll: 0, pitch: 0, heading: 90}}
  - verify: {name: level_h90, capture: verify_level_h90}
  - station: {name: verify_roll180, pose: {roll: 180, pitch: 0, heading: 0}}
  - verify: {name: roll180, capture: verify_roll180}
teardown:
  - power: {on: false}
