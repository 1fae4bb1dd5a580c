# expect: aircraft[1].id: must be a string, got 7
name: bad
duration: 10.0
safe_distance: 60.0
aircraft:
  - id: A
    position: [0, 0, 3248]
    heading: 0
    speed: 80
  - id: 7
    position: [0, 1200, 3248]
    heading: 180
    speed: 80
