# a list at the top level
- name: not-mapping
- track: {}
