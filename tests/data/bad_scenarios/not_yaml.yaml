# expect: line 4, column 14: not valid YAML
name: bad
duration: [10.0
safe_distance: 60
