# yaml-language-server: $schema=../../hil/schema/scenario.schema.json
#
# Robotrace course 2023east: 25.33 m, open, self-crossing, white line on black.
# The point file is in ../tracks/robotrace/ (MIT licence; its source and licence:
# ../tracks/robotrace/README.md and LICENSE).
schema_version: 1
name: robotrace-2023east
description: Thesis robot at l = 125 mm on the robotrace course 2023east (25.33 m), mapping lap then fast lap.
extends: ../base/thesis-robot.yaml

track:
  file: ../tracks/robotrace/2023east.tsv
  line_width_mm: 19.0
  line_color: white
  background_color: black
  closed: false
  marker_spacing_mm: 500.0

robot:
  offset_mm: 125.0

run:
  mode: both
  mapping_speed_mps: 0.5
  control_rate_hz: 1000.0
  seeds: 1
  time_limit_s: 70.0            # per lap: the mapping lap takes ≈ 51 s

specs:
  mapping_error:                 # odometry drift grows with the course: ≈ 0.5 % of its length
    max_mean_mm: 130.0
    max_max_mm: 350.0
  velocity_profile:
    tolerance_pct: 10.0
  lap_time:
    max_s: 34.0                   # fast lap: average ≥ 0.75 m/s
