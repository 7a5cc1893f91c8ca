name: imu-multiposition
description: >
  The multi-position test of the INS's inertial sensors (IEEE Std 1293's multi-position method
  for the accelerometers, docs/methods.md section 8): 18 static positions, gravity along -z, +z,
  -x, +x, -y and +y of the housing, each at headings 0, 120 and 240 deg, in the order `rigctl
  plan --order` gives (the least table motion). At each position the capture averages the raw
  IMU stream beside the attitude. The estimate fits the accelerometers' bias, scale factor and
  non-orthogonality, the housing misalignment they see, the base tilt and the table's geometry
  terms, and the gyro bias from the Earth rate (docs/procedures.md). The calibration goes into
  the INS through the one upload (store, re-power, active sets and CRCs read back), then six
  positions check what is left against the verification tolerances, and a rate check (housing z
  vertical, one revolution each way at two rates) that the gyros turn with the table.
  `rigctl plan` on the simulated rig: 18 min 39 s at the default 40 s per position.
parameters:
  capture_s: {default: 40, type: number, unit: s, min: 0.5, max: 3600, description: averaging time of each position}
  align_timeout_s: {default: 600, type: number, unit: s, description: until the INS has aligned after its boot}
  settle_spread_deg: {default: 0.01, type: number, unit: deg, description: steadiness required before a capture}
  max_spread_deg: {default: 0.05, type: number, unit: deg, description: largest deviation of an attitude sample from its capture mean}
  accel_bias_ug: {default: 300, type: number, unit: ug, min: 0.001, description: "acceptance limit of |accelerometer bias| (3 sigma of the study's 100 ug class)"}
  accel_sf_ppm: {default: 500, type: number, unit: ppm, min: 0.001, description: acceptance limit of |accelerometer scale factor error|}
  accel_nonorth_urad: {default: 500, type: number, unit: urad, min: 0.001, description: acceptance limit of |accelerometer non-orthogonality|}
  gyro_bias_dph: {default: 0.03, type: number, unit: deg/h, min: 0.000001, description: "acceptance limit of |gyro bias| (3 sigma of the study's 0.01 deg/h class)"}
  verify_accel_bias_ug: {default: 60, type: number, unit: ug, min: 0.001, description: "after the upload: the largest |accelerometer bias| left"}
  verify_accel_sf_ppm: {default: 60, type: number, unit: ppm, min: 0.001, description: "after the upload: the largest |scale factor error| left"}
  verify_accel_nonorth_urad: {default: 120, type: number, unit: urad, min: 0.001, description: "after the upload: the largest |non-orthogonality| left"}
  verify_gyro_bias_dph: {default: 0.05, type: number, unit: deg/h, min: 0.000001, description: "after the upload: the largest |gyro bias| left"}
  max_residual_sigma: {default: 5, type: number, min: 1, max: 100, description: largest normalised residual of a position}
  verify_rate1_dps: {default: 20, type: number, unit: deg/s, min: 0.1, description: "after the upload: the rate check's lower rate (housing z vertical, one revolution each way)"}
  verify_rate2_dps: {default: 30, type: number, unit: deg/s, min: 0.1, description: "after the upload: the rate check's higher rate (within the outer axis' limit)"}
  verify_accel_dps2: {default: 20, type: number, unit: deg/s^2, min: 0.1, description: "after the upload: spin-up and braking of the rate check"}
  verify_gyro_sf_ppm: {default: 500, type: number, unit: ppm, min: 0.001, description: "after the upload: the largest |z gyro scale factor error| against the table's rate (the gyros' scale factors are not calibrated here: the INS's own, as found)"}
  verify_gyro_asym_ppm: {default: 100, type: number, unit: ppm, min: 0.001, description: "after the upload: the largest |z gyro scale factor asymmetry|"}
  verify_gyro_misalignment_urad: {default: 20000, type: number, unit: urad, min: 0.001, description: "after the upload: the largest |x, y gyro output per z rate| (the housing misalignment is in it: the rig's 1 deg limit is 17453 urad)"}
defaults:
  wait_ins: {until: aligned, timeout_s: "${align_timeout_s}"}
  settle: {spread_deg: "${settle_spread_deg}", window_s: 0.5, timeout_s: 30}
  capture: {duration_s: "${capture_s}", max_spread_deg: "${max_spread_deg}", imu: true}
setup:
  - drives: {on: true}
  - power: {on: true}
  - wait_ins: {until: booted, timeout_s: 30}
  # Measure the raw sensors: store neutral sets (the sensor calibrations and the misalignment)
  # and re-power; the previous sets are kept in the record (upload.previous, upload.blocks) for
  # ins.restore.
  - upload: {disable: true, sensors: true, off_s: 1, boot_timeout_s: 30}
  - wait_ins: {until: aligned}
main:
  - station: {name: z_down_h000, pose: {roll: 0, pitch: 0, heading: 0}}
  - station: {name: x_down_h000, pose: {roll: 0, pitch: -90, heading: 0}}
  - station: {name: y_down_h000, pose: {roll: 90, pitch: 0, heading: 0}}
  - station: {name: z_up_h000, pose: {roll: 180, pitch: 0, heading: 0}}
  - station: {name: y_up_h000, pose: {roll: -90, pitch: 0, heading: 0}}
  - station: {name: x_up_h000, pose: {roll: 0, pitch: 90, heading: 0}}
  - station: {name: z_down_h120, pose: {roll: 0, pitch: 0, heading: 120}}
  - station: {name: x_down_h120, pose: {roll: 0, pitch: -90, heading: 120}}
  - station: {name: y_down_h120, pose: {roll: 90, pitch: 0, heading: 120}}
  - station: {name: z_up_h120, pose: {roll: 180, pitch: 0, heading: 120}}
  - station: {name: y_up_h120, pose: {roll: -90, pitch: 0, heading: 120}}
  - station: {name: x_up_h120, pose: {roll: 0, pitch: 90, heading: 120}}
  - station: {name: z_down_h240, pose: {roll: 0, pitch: 0, heading: 240}}
  - station: {name: x_down_h240, pose: {roll: 0, pitch: -90, heading: 240}}
  - station: {name: y_down_h240, pose: {roll: 90, pitch: 0, heading: 240}}
  - station: {name: z_up_h240, pose: {roll: 180, pitch: 0, heading: 240}}
  - station: {name: y_up_h240, pose: {roll: -90, pitch: 0, heading: 240}}
  - station: {name: x_up_h240, pose: {roll: 0, pitch: 90, heading: 240}}
  - estimate:
      name: imu
      model: imu-multiposition
      captures: [z_down_h000, z_down_h120, z_down_h240, z_up_h000, z_up_h120, z_up_h240, x_down_h000, x_down_h120, x_down_h240, x_up_h000, x_up_h120, x_up_h240, y_down_h000, y_down_h120, y_down_h240, y_up_h000, y_up_h120, y_up_h240]
      tolerance: {accel_bias_ug: "${accel_bias_ug}", accel_sf_ppm: "${accel_sf_ppm}", accel_nonorth_urad: "${accel_nonorth_urad}", gyro_bias_dph: "${gyro_bias_dph}"}
      max_residual_sigma: "${max_residual_sigma}"
  # Into the INS through the one writer: the accelerometers' bias, scale factor and
  # non-orthogonality and the gyros' bias (gyro scale factor and misalignment nominal), stored,
  # re-powered and read back with their CRCs.
  - upload: {from: imu, off_s: 1, boot_timeout_s: 30}
  - wait_ins: {until: aligned}
  # The check after the re-power: six positions (gravity along each housing axis both ways) on
  # the calibrated sensors; what is left must be within the verification tolerances.
  - station: {name: verify_z_down, pose: {roll: 0, pitch: 0, heading: 0}}
  - station: {name: verify_x_up, pose: {roll: 0, pitch: 90, heading: 0}}
  - station: {name: verify_y_up, pose: {roll: -90, pitch: 0, heading: 0}}
  - station: {name: verify_z_up, pose: {roll: 180, pitch: 0, heading: 0}}
  - station: {name: verify_y_down, pose: {roll: 90, pitch: 0, heading: 0}}
  - station: {name: verify_x_down, pose: {roll: 0, pitch: -90, heading: 0}}
  - estimate:
      name: imu_verify
      model: imu-multiposition
      captures: [verify_z_down, verify_x_up, verify_y_up, verify_z_up, verify_y_down, verify_x_down]
      tolerance: {accel_bias_ug: "${verify_accel_bias_ug}", accel_sf_ppm: "${verify_accel_sf_ppm}", accel_nonorth_urad: "${verify_accel_nonorth_urad}", gyro_bias_dph: "${verify_gyro_bias_dph}"}
      max_residual_sigma: "${max_residual_sigma}"
  # The rate check: housing z along the vertical outer axis, one revolution each way at two rates
  # on the calibrated output; the z gyro must turn with the table (a rate-transfer estimate of
  # that one axis, docs/procedures.md).
  - move: {pose: {roll: 0, pitch: 0, heading: 0}}
  - capture: {name: verify_rate1_plus, rotate: {axis: outer, rate_dps: "${verify_rate1_dps}", revolutions: 1, accel_dps2: "${verify_accel_dps2}"}}
  - capture: {name: verify_rate1_minus, rotate: {axis: outer, rate_dps: "-${verify_rate1_dps}", revolutions: 1, accel_dps2: "${verify_accel_dps2}"}}
  - capture: {name: verify_rate2_plus, rotate: {axis: outer, rate_dps: "${verify_rate2_dps}", revolutions: 1, accel_dps2: "${verify_accel_dps2}"}}
  - capture: {name: verify_rate2_minus, rotate: {axis: outer, rate_dps: "-${verify_rate2_dps}", revolutions: 1, accel_dps2: "${verify_accel_dps2}"}}
  - estimate:
      name: imu_verify_rate
      model: gyro-rate-transfer
      captures: [verify_rate1_plus, verify_rate1_minus, verify_rate2_plus, verify_rate2_minus]
      tolerance: {gyro_sf_ppm: "${verify_gyro_sf_ppm}", gyro_asym_ppm: "${verify_gyro_asym_ppm}", gyro_misalignment_urad: "${verify_gyro_misalignment_urad}"}
      max_residual_sigma: "${max_residual_sigma}"
teardown:
  - power: {on: false}
