# extends cycle_b.yaml, which extends this file
name: cycle-a
extends: cycle_b.yaml
