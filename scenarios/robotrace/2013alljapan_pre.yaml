# yaml-language-server: $schema=../../hil/schema/scenario.schema.json
#
# Robotrace course 2013alljapan_pre: 11.39 m, open, self-crossing, white line on black.
# The point file is in ../tracks/robotrace/ (MIT licence; its source and licence:
# ../tracks/robotrace/README.md and LICENSE).
schema_version: 1
name: robotrace-2013alljapan_pre
description: Thesis robot at l = 125 mm on the robotrace course 2013alljapan_pre (11.39 m), mapping lap then fast lap.
extends: ../base/thesis-robot.yaml

track:
  file: ../tracks/robotrace/2013alljapan_pre.tsv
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
  time_limit_s: 30.0            # per lap: the mapping lap takes ≈ 23 s

specs:
  velocity_profile:
    tolerance_pct: 10.0
  lap_time:
    max_s: 16.0                   # fast lap: average ≥ 0.75 m/s
