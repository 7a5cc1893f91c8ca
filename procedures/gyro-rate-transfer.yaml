name: gyro-rate-transfer
description: >
  The rate-transfer test of the INS's gyros (IEEE Std 952's rate tests, docs/methods.md section
  8): the outer (vertical, continuous) axis turns at three rates, both directions, with the
  housing's z, y and x axis in turn along it. Each capture spins the axis up through the safety
  supervisor, waits until the table reports the rate, and averages the raw IMU stream over a
  whole number of revolutions (the Earth rate and gravity across the axis, so the table's tilt
  and a g-sensitivity, cancel), then brakes and holds. The estimate fits each gyro's scale
  factor, its asymmetry (+ against - rate) and the six misalignment terms of the gyro triad
  against the housing, with a bias per orientation, by weighted least squares with its
  covariance, residuals and an uncertainty budget (noise, the table's rate accuracy
  sensor.table_rate_accuracy_ppm, the time base, the table axis' direction). It measures the
  gyros as found (what the INS outputs with the calibration it applies) and uploads nothing
  (docs/procedures.md says why). `rigctl plan` on the simulated rig: 12 min 26 s.
parameters:
  rate1_dps: {default: 10, type: number, unit: deg/s, min: 0.1, description: the lowest rate}
  rate2_dps: {default: 20, type: number, unit: deg/s, min: 0.1, description: the middle rate}
  rate3_dps: {default: 30, type: number, unit: deg/s, min: 0.1, description: the highest rate (within the outer axis' limit)}
  revolutions1: {default: 1, type: number, min: 1, max: 1000, description: whole revolutions averaged at rate1}
  revolutions2: {default: 2, type: number, min: 1, max: 1000, description: whole revolutions averaged at rate2}
  revolutions3: {default: 3, type: number, min: 1, max: 1000, description: whole revolutions averaged at rate3}
  accel_dps2: {default: 10, type: number, unit: deg/s^2, min: 0.1, description: spin-up and braking of the outer axis (within its limit)}
  align_timeout_s: {default: 600, type: number, unit: s, description: until the INS has aligned after its boot}
  gyro_sf_ppm: {default: 500, type: number, unit: ppm, min: 0.001, description: acceptance limit of |gyro scale factor error|}
  gyro_asym_ppm: {default: 100, type: number, unit: ppm, min: 0.001, description: acceptance limit of |gyro scale factor asymmetry|}
  gyro_misalignment_urad: {default: 20000, type: number, unit: urad, min: 0.001, description: "acceptance limit of |gyro misalignment| against the housing: the housing misalignment is in it (the rig's 1 deg misalignment limit is 17453 urad)"}
  max_residual_sigma: {default: 5, type: number, min: 1, max: 100, description: largest normalised residual of a run}
defaults:
  wait_ins: {until: aligned, timeout_s: "${align_timeout_s}"}
  capture: {imu: true}
setup:
  - drives: {on: true}
  - power: {on: true}
  - wait_ins: {until: aligned}
main:
  # Housing z along the vertical outer axis: its gyro sees the table's rate.
  - move: {pose: {roll: 0, pitch: 0, heading: 0}}
  - capture: {name: z_down_rate1_plus, rotate: {axis: outer, rate_dps: "${rate1_dps}", revolutions: "${revolutions1}", accel_dps2: "${accel_dps2}"}}
  - capture: {name: z_down_rate1_minus, rotate: {axis: outer, rate_dps: "-${rate1_dps}", revolutions: "${revolutions1}", accel_dps2: "${accel_dps2}"}}
  - capture: {name: z_down_rate2_plus, rotate: {axis: outer, rate_dps: "${rate2_dps}", revolutions: "${revolutions2}", accel_dps2: "${accel_dps2}"}}
  - capture: {name: z_down_rate2_minus, rotate: {axis: outer, rate_dps: "-${rate2_dps}", revolutions: "${revolutions2}", accel_dps2: "${accel_dps2}"}}
  - capture: {name: z_down_rate3_plus, rotate: {axis: outer, rate_dps: "${rate3_dps}", revolutions: "${revolutions3}", accel_dps2: "${accel_dps2}"}}
  - capture: {name: z_down_rate3_minus, rotate: {axis: outer, rate_dps: "-${rate3_dps}", revolutions: "${revolutions3}", accel_dps2: "${accel_dps2}"}}
  # Housing y along the vertical outer axis: its gyro sees the table's rate.
  - move: {pose: {roll: 90, pitch: 0, heading: 0}}
  - capture: {name: y_down_rate1_plus, rotate: {axis: outer, rate_dps: "${rate1_dps}", revolutions: "${revolutions1}", accel_dps2: "${accel_dps2}"}}
  - capture: {name: y_down_rate1_minus, rotate: {axis: outer, rate_dps: "-${rate1_dps}", revolutions: "${revolutions1}", accel_dps2: "${accel_dps2}"}}
  - capture: {name: y_down_rate2_plus, rotate: {axis: outer, rate_dps: "${rate2_dps}", revolutions: "${revolutions2}", accel_dps2: "${accel_dps2}"}}
  - capture: {name: y_down_rate2_minus, rotate: {axis: outer, rate_dps: "-${rate2_dps}", revolutions: "${revolutions2}", accel_dps2: "${accel_dps2}"}}
  - capture: {name: y_down_rate3_plus, rotate: {axis: outer, rate_dps: "${rate3_dps}", revolutions: "${revolutions3}", accel_dps2: "${accel_dps2}"}}
  - capture: {name: y_down_rate3_minus, rotate: {axis: outer, rate_dps: "-${rate3_dps}", revolutions: "${revolutions3}", accel_dps2: "${accel_dps2}"}}
  # Housing x along the vertical outer axis: its gyro sees the table's rate.
  - move: {pose: {roll: 0, pitch: -90, heading: 0}}
  - capture: {name: x_down_rate1_plus, rotate: {axis: outer, rate_dps: "${rate1_dps}", revolutions: "${revolutions1}", accel_dps2: "${accel_dps2}"}}
  - capture: {name: x_down_rate1_minus, rotate: {axis: outer, rate_dps: "-${rate1_dps}", revolutions: "${revolutions1}", accel_dps2: "${accel_dps2}"}}
  - capture: {name: x_down_rate2_plus, rotate: {axis: outer, rate_dps: "${rate2_dps}", revolutions: "${revolutions2}", accel_dps2: "${accel_dps2}"}}
  - capture: {name: x_down_rate2_minus, rotate: {axis: outer, rate_dps: "-${rate2_dps}", revolutions: "${revolutions2}", accel_dps2: "${accel_dps2}"}}
  - capture: {name: x_down_rate3_plus, rotate: {axis: outer, rate_dps: "${rate3_dps}", revolutions: "${revolutions3}", accel_dps2: "${accel_dps2}"}}
  - capture: {name: x_down_rate3_minus, rotate: {axis: outer, rate_dps: "-${rate3_dps}", revolutions: "${revolutions3}", accel_dps2: "${accel_dps2}"}}
  - estimate:
      name: gyro
      model: gyro-rate-transfer
      captures: [z_down_rate1_plus, z_down_rate1_minus, z_down_rate2_plus, z_down_rate2_minus, z_down_rate3_plus, z_down_rate3_minus, y_down_rate1_plus, y_down_rate1_minus, y_down_rate2_plus, y_down_rate2_minus, y_down_rate3_plus, y_down_rate3_minus, x_down_rate1_plus, x_down_rate1_minus, x_down_rate2_plus, x_down_rate2_minus, x_down_rate3_plus, x_down_rate3_minus]
      tolerance: {gyro_sf_ppm: "${gyro_sf_ppm}", gyro_asym_ppm: "${gyro_asym_ppm}", gyro_misalignment_urad: "${gyro_misalignment_urad}"}
      max_residual_sigma: "${max_residual_sigma}"
teardown:
  - power: {on: false}
