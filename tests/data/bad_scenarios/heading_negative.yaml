# expect: aircraft[1].heading: must be in [0, 360) deg, got -90
name: bad
duration: 10.0
safe_distance: 60.0
aircraft:
  - id: A
    position: [0, 0, 3248]
    heading: 0
    speed: 80
  - id: B
    position: [0, 1200, 3248]
    heading: -90
    speed: 80
