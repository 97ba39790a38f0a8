# yaml-language-server: $schema=../../hil/schema/scenario.schema.json
#
# Robotrace course 2018student: 28.88 m, open, self-crossing, white line on black.
# The point file is in ../tracks/robotrace/ (MIT licence; its source and licence:
# ../tracks/robotrace/README.md and LICENSE).
schema_version: 1
name: robotrace-2018student
description: Thesis robot at l = 125 mm on the robotrace course 2018student (28.88 m), mapping lap then fast lap.
extends: ../base/thesis-robot.yaml

track:
  file: ../tracks/robotrace/2018student.tsv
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
  time_limit_s: 80.0            # per lap: the mapping lap takes ≈ 58 s

specs:
  mapping_error:                 # odometry drift grows with the course: ≈ 0.5 % of its length
    max_mean_mm: 150.0
    max_max_mm: 400.0
  shape_error:
    max_mean_mm: 20.0
  velocity_profile:
    tolerance_pct: 10.0
  lap_time:
    max_s: 39.0                   # fast lap: average ≥ 0.75 m/s
