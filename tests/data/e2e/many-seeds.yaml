# The short course over many seeds: a batch long enough (~10 s wall) to interrupt with Ctrl-C.
schema_version: 1
name: many-seeds
extends: short.yaml

run:
  seeds: 60
