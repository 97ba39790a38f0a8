# the base file does not exist
name: missing-extends
extends: base/nowhere.yaml
track:
  segments:
    - straight: {length_mm: 500}
