# The short course with a mapping-error limit no run can meet: the run fails its spec.
schema_version: 1
name: short-fail
extends: short.yaml

specs:
  mapping_error: {max_mean_mm: 0.001, max_max_mm: 150.0}
