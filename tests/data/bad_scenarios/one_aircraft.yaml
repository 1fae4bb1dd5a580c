# expect: aircraft: at least two aircraft are needed, got 1
name: bad
duration: 10.0
safe_distance: 60.0
aircraft:
  - id: A
    position: [0, 0, 3248]
    heading: 0
    speed: 80
