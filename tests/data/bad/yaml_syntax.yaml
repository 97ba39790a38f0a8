# malformed YAML: an unclosed flow sequence
name: yaml-syntax
track:
  segments:
    - straight: {length_mm: 500
    - corner: left
