# yaml-language-server: $schema=../hil/schema/scenario.schema.json
#
# The default scenario: the thesis robot on a thesis-like closed course of 9.43 m
# (straights, arcs of 150–400 mm radius, two zero-radius right angles, four S-bends).
# The loop runs counter-clockwise; its turns add up to exactly +360° and every
# piece is a multiple of 90° or a ±45° S-bend mirrored on the other leg, so it
# closes exactly on its start point.
schema_version: 1
name: default
description: Thesis robot at l = 125 mm on a closed thesis-like course, mapping lap then fast lap.
extends: base/thesis-robot.yaml

track:
  closed: true
  line_width_mm: 19.0
  line_color: black
  background_color: white
  marker_spacing_mm: 500.0
  start: {x_mm: 0.0, y_mm: 0.0, heading_deg: 0.0}
  segments:
    # bottom leg, eastbound
    - straight: {length_mm: 1000}
    - arc: {radius_mm: 250, angle_deg: 45}     # S-bend 1
    - arc: {radius_mm: 250, angle_deg: -45}
    - straight: {length_mm: 600}
    # right side, northbound
    - arc: {radius_mm: 400, angle_deg: 90}
    - straight: {length_mm: 300}
    - arc: {radius_mm: 150, angle_deg: -90}    # S-bend 2
    - arc: {radius_mm: 150, angle_deg: 90}
    - straight: {length_mm: 700}               # l = 200 mm settles after the R = 150 mm S-bend
    - corner: left                             # right angle 1
    # top leg, westbound
    - straight: {length_mm: 800}
    - arc: {radius_mm: 250, angle_deg: 45}     # S-bend 3, mirrors S-bend 1
    - arc: {radius_mm: 250, angle_deg: -45}
    - straight: {length_mm: 500}
    - arc: {radius_mm: 200, angle_deg: 90}     # S-bend 4
    - arc: {radius_mm: 200, angle_deg: -90}
    - straight: {length_mm: 1200}
    - corner: left                             # right angle 2
    # left side, southbound, and back to the start
    - straight: {length_mm: 1100}
    - arc: {radius_mm: 200, angle_deg: 90}
    - straight: {length_mm: 400}

robot:
  offset_mm: 125.0

run:
  mode: both
  seeds: 1
  time_limit_s: 40.0            # per lap: the mapping lap takes ≈ 18 s

specs:
  velocity_profile:
    tolerance_pct: 10.0
  lap_time:
    max_s: 14.0                   # fast lap: average ≥ 0.67 m/s on 9.43 m
