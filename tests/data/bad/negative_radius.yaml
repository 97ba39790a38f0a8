# an arc of negative radius
name: negative-radius
track:
  segments:
    - straight: {length_mm: 500}
    - arc: {radius_mm: -150, angle_deg: 90}
