# yaml-language-server: $schema=../../hil/schema/scenario.schema.json
#
# Thesis experiment 5.1, with scheduling: the same run as right-angle-unscheduled
# but with the proportional gain scaled by l_n / l_i (eq. 2.20). No oscillation:
# `right_angle_oscillation` must PASS.
schema_version: 1
name: thesis-right-angle-scheduled
description: Gains tuned at 200 mm, run at 50 mm, offset-scheduled PID (2.20) — no oscillation.
extends: right-angle-unscheduled.yaml

firmware:
  offset_scheduling: true
