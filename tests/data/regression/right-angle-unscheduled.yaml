# The same test (same name) with the plain PID (eq. 2.16): the "regressed firmware".
schema_version: 1
extends: right-angle.yaml

firmware:
  offset_scheduling: false
