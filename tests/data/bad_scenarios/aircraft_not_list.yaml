# expect: aircraft: must be a list of aircraft, got a mapping
name: bad
duration: 10.0
safe_distance: 60.0
aircraft:
  A: {heading: 0}
