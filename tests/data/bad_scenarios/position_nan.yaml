# expect: aircraft[0].position[1]: must be finite, got nan
name: bad
duration: 10.0
safe_distance: 60.0
aircraft:
  - id: A
    position: [0, .nan, 3248]
    heading: 0
    speed: 80
  - id: B
    position: [0, 1200, 3248]
    heading: 180
    speed: 80
