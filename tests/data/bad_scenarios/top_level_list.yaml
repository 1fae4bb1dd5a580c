# expect: top level: must be a mapping, got a list
- name: bad
- duration: 10
