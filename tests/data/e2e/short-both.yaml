schema_version: 1
name: short-both
extends: short.yaml
robot:
  offset_mm: [100, 150]
run:
  mode: both
  seeds: 2
specs:
  velocity_profile: {tolerance_pct: 10.0}
  lap_time: {max_s: 10.0}
