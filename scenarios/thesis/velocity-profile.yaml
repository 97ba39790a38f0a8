# yaml-language-server: $schema=../../hil/schema/scenario.schema.json
#
# Thesis experiment 5.4: the velocity profile per offset on an arc-heavy track.
# A smaller offset gives a robot path of lower curvature in the arcs, so the
# global corner speed of eq. 4.1 falls as the offset grows.
schema_version: 1
name: thesis-velocity-profile
description: Corner speed (4.1) and fast lap per offset on an arc-heavy closed track (thesis 5.4).
extends: ../base/thesis-robot.yaml

track:
  closed: true
  segments:                 # a stadium with an S-bend on each leg: closes by symmetry
    - straight: {length_mm: 400}
    - arc: {radius_mm: 150, angle_deg: 90}
    - arc: {radius_mm: 150, angle_deg: -90}
    - straight: {length_mm: 400}
    - arc: {radius_mm: 250, angle_deg: 180}
    - straight: {length_mm: 400}
    - arc: {radius_mm: 150, angle_deg: 90}
    - arc: {radius_mm: 150, angle_deg: -90}
    - straight: {length_mm: 400}
    - arc: {radius_mm: 250, angle_deg: 180}

robot:
  offset_mm: [50, 75, 100, 125, 150, 175, 200]

run:
  mode: both
  seeds: 1
  time_limit_s: 40.0

specs:
  stays_on_line:
    reference: sensor_bar
  velocity_profile:
    tolerance_pct: 10.0
