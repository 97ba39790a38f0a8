# a quoted number: the JSON Schema rejects it, so the loader does too
name: quoted-number
track:
  segments:
    - straight: {length_mm: "500"}
