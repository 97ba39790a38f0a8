# the point file does not exist
name: missing-track-file
track:
  file: nowhere.tsv
