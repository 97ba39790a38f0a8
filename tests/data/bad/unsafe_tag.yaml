# a Python object tag: safe loading refuses it
name: !!python/object/apply:os.system ["echo unsafe"]
track:
  segments:
    - straight: {length_mm: 500}
