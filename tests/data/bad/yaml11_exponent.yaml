# YAML 1.1 reads 1e3 as text
name: yaml11-exponent
track:
  segments:
    - straight: {length_mm: 1e3}
