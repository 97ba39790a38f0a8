# The short open course (1.7 m) with both laps, for the processor-in-the-loop tests:
# ~5 000 control steps, which QEMU's UART passes in seconds (docs/qemu.md).
schema_version: 1
name: qemu-short
extends: ../e2e/short.yaml
run:
  mode: both
specs:
  velocity_profile: {tolerance_pct: 10.0}
  lap_time: {max_s: 10.0}
