# an arc with 'radius' instead of 'radius_mm'
name: unknown-key
track:
  segments:
    - straight: {length_mm: 500}
    - arc:
        radius: 200
        angle_deg: 90
