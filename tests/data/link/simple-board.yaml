# The C host example (board/host/simple_board.c) on the short course: it keeps no map,
# so only the driving is judged.
schema_version: 1
name: simple-board
extends: ../e2e/short.yaml
specs:
  right_angle_oscillation: null
  mapping_error: null
  shape_error: null
  map_length_error: null
  stays_on_line: {}
  lap_time: {max_s: 8.0}
