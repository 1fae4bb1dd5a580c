# expect: aircraft[1]: must be a mapping, got 'B' (a string)
name: bad
duration: 10.0
safe_distance: 60.0
aircraft:
  - id: A
    position: [0, 0, 3248]
    heading: 0
    speed: 80
  - B
  - id: B
    position: [0, 1200, 3248]
    heading: 180
    speed: 80
