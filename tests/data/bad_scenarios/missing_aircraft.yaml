# expect: aircraft: required key is missing
name: bad
duration: 10.0
safe_distance: 60.0
