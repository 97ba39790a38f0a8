# Regression tests: a short course with one right angle, gains tuned at 200 mm run at
# 50 mm with offset scheduling (eq. 2.20) — the "good firmware" of the comparisons.
schema_version: 1
name: regression-right-angle
description: 1.3 m open course with one right angle at l = 50 mm, scheduled PID.
extends: ../../../scenarios/base/thesis-robot.yaml

track:
  closed: false
  segments:
    - straight: {length_mm: 600}
    - corner: right
    - straight: {length_mm: 700}

robot:
  offset_mm: 50.0

firmware:
  tuned_offset_mm: 200.0
  offset_scheduling: true

run:
  mode: mapping
  time_limit_s: 10.0

specs:
  right_angle_oscillation:
    dead_band_mm: 2.0
    max_sign_changes: 1
    max_overshoot_mm: 15.0
    max_settling_mm: 400.0
    window_mm: 600.0
  stays_on_line:
    reference: sensor_bar
