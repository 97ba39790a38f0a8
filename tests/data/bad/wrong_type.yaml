# a string where a number belongs
name: wrong-type
track:
  segments:
    - straight: {length_mm: 500}
robot:
  wheel_diameter_mm: abc
