# a switch is true or false, not yes
name: yes-switch
track:
  segments:
    - straight: {length_mm: 500}
firmware:
  offset_scheduling: "yes"
