# The short course, but placed far from the origin and heading north: a `--track`
# point file that starts at the origin heading east must move the start pose with it.
schema_version: 1
name: short-placed
extends: short.yaml

track:
  start: {x_mm: 3000.0, y_mm: -2000.0, heading_deg: 90.0}
