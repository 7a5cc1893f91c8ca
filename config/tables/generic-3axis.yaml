# Register map of a 3-axis rate-table controller per docs/icd.md §A (profile generic-3axis).
# Addresses are zero-based PDU addresses. A controller with another layout or word order gets
# its own file like this one; the driver (drivers/table/modbus_rate_table.hpp) reads it.
profile: generic-3axis
profile_version: 256            # 0x0100, what input register profile_version must report
word_order: abcd                # float32 word order: abcd, cdab, badc, dcba
watchdog_ms: 1000               # the controller's watchdog period at power-up
command_ack_timeout_ms: 500     # how long a command waits for ack_seq

coils:
  drives_enable: 0
  stop: 1
  fault_reset: 2

discrete_inputs:
  interlock_closed: 0
  estop_ok: 1
  drives_enabled: 2
  fault: 3
  remote: 4

input_registers:
  axis_block: {base: 0, stride: 16}      # axis block k at base + stride * k
  axis: {position_deg: 0, rate_dps: 2, state: 4, fault_code: 5, ack_seq: 6, reject_code: 7}
  heartbeat_echo: 48
  profile_version: 49
  controller_time_ms: 50                 # u32, high word first

holding_registers:
  axis_block: {base: 100, stride: 16}
  axis: {mode: 0, target_deg: 1, rate_dps: 3, accel_dps2: 5, seq: 7}
  heartbeat: 200
  watchdog_ms: 201

# block: the axis block index k on the wire. travel: unlimited, or {min_deg, max_deg}.
axes:
  - {axis: inner, block: 0, travel: unlimited, max_rate_dps: 300, max_accel_dps2: 200}
  - {axis: middle, block: 1, travel: {min_deg: -95, max_deg: 95}, max_rate_dps: 100, max_accel_dps2: 100}
  - {axis: outer, block: 2, travel: unlimited, max_rate_dps: 300, max_accel_dps2: 200}
