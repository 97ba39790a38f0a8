# A short open course for end-to-end tests: 1.7 m, a mapping lap of ~3.5 s simulated.
schema_version: 1
name: short
description: 1.7 m open segment course (straight, gentle arc, straight) for fast end-to-end tests.
extends: ../../../scenarios/base/thesis-robot.yaml

track:
  closed: false
  segments:
    - straight: {length_mm: 600}
    - arc: {radius_mm: 500, angle_deg: 45}
    - straight: {length_mm: 700}

run:
  mode: mapping
  seeds: 1
  time_limit_s: 10.0
