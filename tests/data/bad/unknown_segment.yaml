# a misspelt segment kind
name: unknown-segment
track:
  segments:
    - straight: {length_mm: 500}
    - arcc: {radius_mm: 150, angle_deg: 90}
