# the same key twice in one mapping
name: duplicate-key
track:
  segments:
    - straight: {length_mm: 500}
robot:
  offset_mm: 100
  offset_mm: 150
