# yaml-language-server: $schema=../../hil/schema/scenario.schema.json
#
# Thesis experiment 5.4: the velocity profile per offset on an arc-heavy track.
# On an arc of radius R the wheel axis runs on r = √(R² − l²): a smaller offset
# gives a robot path of lower curvature, so the global corner speed of eq. 4.1
# falls as the offset grows.
# The fast lap at that speed leaves the line at l = 175 and 200 mm (lap_completed
# fails, `hil run` exits 1): the line loop has no integral term, so on an arc the
# line settles off the bar centre by h ≈ u / k_p' with k_p' = k_p·l_n/l (2.20) falling
# as 1/l — at ≈ 1 m/s on R = 250 mm, h ≈ 21 mm at 50 mm, 53 mm at 125 mm and the bar's
# 60 mm edge at 175 mm (docs/firmware.md, Limits seen in closed loop).
schema_version: 1
name: thesis-velocity-profile
description: Corner speed (4.1) and fast lap per offset on an arc-heavy closed track (thesis 5.4).
extends: ../base/thesis-robot.yaml

track:
  closed: true
  segments:                 # an arc-heavy stadium: long constant-radius turns
    - straight: {length_mm: 500}
    - arc: {radius_mm: 250, angle_deg: 180}
    - straight: {length_mm: 500}
    - arc: {radius_mm: 250, angle_deg: 180}

robot:
  offset_mm: [50, 75, 100, 125, 150, 175, 200]

firmware:
  curvature_window_mm: 300.0   # moving mean of K_r (step 1 of 4.2) long enough to smooth the arc entries

run:
  mode: both
  seeds: 1
  time_limit_s: 40.0

specs:
  stays_on_line:
    reference: sensor_bar
  velocity_profile:
    tolerance_pct: 10.0
