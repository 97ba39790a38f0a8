# inline segments and a point file at once
name: both-sources
track:
  segments:
    - straight: {length_mm: 500}
  file: both_sources.yaml
