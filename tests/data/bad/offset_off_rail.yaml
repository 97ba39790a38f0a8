# an offset beyond the end of the sensor bar's rail
name: offset-off-rail
track:
  segments:
    - straight: {length_mm: 500}
robot:
  rail_mm: [40, 220]
  offset_mm: [50, 125, 250]
