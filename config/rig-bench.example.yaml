# An example bench without a rate table: the INS on a surface plate or in its airframe, the
# methods by hand only (procedures/method2-surface-plate.yaml, method3-standing-reversal-by-
# hand.yaml, method4-airframe.yaml). The INS power relay on Modbus RTU and the INS on SocketCAN
# can0 are still the rig's. rigd runs with `table: none`: no table is connected or watched,
# every table command is refused with what to do, and a procedure that moves the table or
# switches its drives is refused at validation. Copy it, then put in your bench's relay and CAN
# addresses and its fixtures. Every key is described in docs/daemon.md.
table: none
relay:
  endpoint:
    name: relay
    rtu: {device: /dev/ttyUSB0, baud: 115200, parity: N, data_bits: 8, stop_bits: 1}
    unit_id: 2
    response_timeout_ms: 300
can:
  transport: socketcan
  interface: can0
ins:
  node_id: 0x10
  sdo_timeout_ms: 500
  heartbeat_period_ms: 100
  heartbeat_timeout_ms: 350
limits:                                   # no axes: there is no table to limit
  misalignment_limit_deg: 1.0
sensor:
  accel_bias_ug: 100
  gyro_bias_dph: 0.01
  attitude_noise_deg: 0.002
  latitude_deg: 35
  sample_rate_hz: 100
api:
  socket: /run/rig/rigd.sock
  mode: "0660"
  group: rig
  allowed_groups: [rig]
sessions:
  dir: /var/lib/rig/sessions
rig:                                      # recorded with every session (docs/records.md)
  id: lab-bench-1
  reference: {model: "surface plate, grade 00", serial: "SP-0107", calibration_due: 2027-06-30}
results: {sqlite: /var/lib/rig/sessions/results.sqlite}
fixtures:                                 # the bench's manual fixtures (docs/daemon.md)
  # The surface plate of methods 2 and 3 by hand: its flatness between the places the housing
  # stands on, and how well the housing returns against its stop after a turn (1-sigma, deg).
  surface-plate: {kind: manual, flatness_sigma_deg: 0.001, reseat_sigma_deg: 0.0005}
  # The airframe of method 4: the equipment bay's locating pins and the cradle's roll index.
  airframe: {kind: manual, flatness_sigma_deg: 0.002, reseat_sigma_deg: 0.001}
