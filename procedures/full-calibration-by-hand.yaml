name: full-calibration-by-hand
description: >
  The full calibration as the study did it (docs/methods.md, "Methods 2-4 by hand"): method 1
  on the rate table, then the operator takes the INS off the table for method 2 on the surface
  plate (turned 180 deg about its vertical) and method 4 in the airframe (rolled 180 deg in its
  cradle), and puts it back on the table. The three results are compared and the best is
  uploaded (upload: {from: best}: method 1, the only one with all three axes, which must agree
  with methods 2 and 4 on the axes they observe); the INS is re-powered and the compensated
  attitude verified on the table at roll 180 and level at heading 90. While the INS is off the
  table its drives are off and nothing moves it: the table parks level, its drives go off
  before the first prompt and on again only after the operator confirms the INS is back on its
  mount. rigd checks each turn by hand from the INS's attitude (180 +- 10 deg) and prompts again
  when it was not made. About 60 s of machine time on rig-sim, plus the operator's.
parameters:
  capture_s: {default: 3, type: number, unit: s, min: 0.5, max: 600, description: averaging time of each capture}
  align_timeout_s: {default: 120, type: number, unit: s, description: "until the INS has aligned after a move, a placing or a re-power"}
  settle_spread_deg: {default: 0.01, type: number, unit: deg, description: steadiness required before a capture}
  max_spread_deg: {default: 0.05, type: number, unit: deg, description: largest deviation of a sample from its capture mean}
  off_s: {default: 1, type: number, unit: s, min: 0.1, max: 60, description: power-off time of the re-power after the store}
  level_tolerance_deg: {default: 0.03, type: number, unit: deg, min: 0.0001, max: 1, description: "verification tolerance, roll and pitch"}
  yaw_tolerance_deg: {default: 0.2, type: number, unit: deg, min: 0.0001, max: 2, description: "verification tolerance, yaw"}
  prompt_timeout_s: {default: 600, type: number, unit: s, min: 1, max: 86400, description: how long each prompt waits for the operator}
defaults:
  prompt: {timeout_s: "${prompt_timeout_s}"}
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
  # Method 1 on the rate table.
  - station: {name: roll180, pose: {roll: 180, pitch: 0, heading: 0}}
  # Park the table level and switch its drives off: nothing moves it while the operator's
  # hands are at the INS (the validator refuses a station on a fixture with the drives on).
  - move: {pose: {roll: 0, pitch: 0, heading: 0}}
  - drives: {on: false}
  # Method 2 on the surface plate.
  - station:
      name: h0
      fixture: surface-plate
      pose: {roll: 0, pitch: 0, heading: 0}
      prompt: >
        The table is parked level with its drives off. Unclamp the INS from the table's mount,
        keeping its cable connected, and put it on the surface plate, its base flat on the
        plate and its side against the plate's stop, connector towards you. Let go of it and
        confirm.
  - station:
      name: h180
      fixture: surface-plate
      pose: {roll: 0, pitch: 0, heading: 180}
      prompt: >
        Turn the INS 180 deg about its vertical on the plate, its other side against the same
        stop, connector away from you. Let go of it and confirm.
  # Method 4 in the airframe.
  - station:
      name: roll0
      fixture: airframe
      pose: {roll: 0, pitch: 0, heading: 0}
      prompt: >
        Take the INS off the surface plate and mount it in the airframe's equipment bay on its
        locating pins and tighten the four screws; the airframe level in its cradle, index mark
        at 0. Let go of it and confirm.
  - station:
      name: roll180_airframe
      fixture: airframe
      pose: {roll: 180, pitch: 0, heading: 0}
      prompt: >
        Roll the airframe 180 deg about its own axis in the cradle, index mark at 180, and lock
        it. Let go of it and confirm.
  # Back on the table: its drives go on after this answer, and it moves.
  - name: back-on-the-table
    prompt:
      text: >
        Roll the airframe back to index mark 0, take the INS out of it and clamp it on the
        table's mount as it was at the start, connector towards the table's base. Step clear of
        the table and confirm: its drives go on and it moves.
  - drives: {on: true}
  - compute: {method: rate-table, name: m1, capture: roll180}
  - compute: {method: level-reversal, name: m2, before: h0, after: h180}
  - compute: {method: roll-reversal, name: m4, before: roll0, after: roll180_airframe}
  - upload: {from: best, off_s: "${off_s}", boot_timeout_s: 30}
  - station: {name: verify_roll180, pose: {roll: 180, pitch: 0, heading: 0}}
  - verify: {name: roll180, capture: verify_roll180}
  - station: {name: verify_level_h90, pose: {roll: 0, pitch: 0, heading: 90}}
  - verify: {name: level_h90, capture: verify_level_h90}
  - report: {compare: [m1, m2, m4], final: best}
teardown:
  - power: {on: false}
