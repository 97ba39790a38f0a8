# yaml-language-server: $schema=../../hil/schema/scenario.schema.json
#
# Thesis experiment 5.2: seven offsets × seven mapping runs on the default track.
# Mapping error (equal line length) rises with the offset; shape error per offset.
# The gearboxes have 2° of backlash (the thesis saw gear play on reversals): the
# wheel-speed loop rattles in the play, the encoder-side heading wobbles by a few
# mrad, and the line point (3.9) wobbles by l·Δθ — the orientation error amplified
# by the offset (eq. 3.24). The wobble lengthens the mapped line, most in the
# corners, so points of equal line length drift apart along the lap (Fig. 5.4/5.5).
schema_version: 1
name: thesis-offset-sweep
description: Offsets 50–200 mm × 7 seeds, mapping lap on the default track (thesis 5.2).
extends: ../default.yaml

robot:
  offset_mm: [50, 75, 100, 125, 150, 175, 200]

plant:
  motor: {backlash_deg: 2.0}

run:
  mode: mapping
  seeds: 7
  off_line_limit_mm: 120.0     # at l = 200 mm the bar cannot stay on an R = 100 mm arc (l > R)

# The errors are what this experiment measures, and they grow with l by design: the limits
# below are guards that hold at every offset (about 1.4× the worst of the 49 runs), so a change
# that breaks the experiment fails the sweep while the measurement itself passes.
specs:
  right_angle_oscillation: null  # thesis 5.1 is its own experiment (right-angle-*.yaml)
  mapping_error:
    max_mean_mm: 400.0           # worst run: 294 mm (l = 200 mm)
    max_max_mm: 900.0            # 630 mm
  shape_error:
    max_mean_mm: 45.0            # 32 mm
  map_length_error:
    max_pct: 10.0                # 6.9 %
  stays_on_line:
    reference: sensor_bar
  lap_time:
    max_s: 25.0                # the mapping lap (default.yaml's 14 s is for the fast lap): 9.43 m at 0.5 m/s
