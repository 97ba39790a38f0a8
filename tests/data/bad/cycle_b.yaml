# extends cycle_a.yaml, which extends this file
name: cycle-b
extends: cycle_a.yaml
track:
  segments:
    - straight: {length_mm: 500}
