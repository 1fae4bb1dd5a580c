# expect: aircraft[0].position: must be a list of 3 numbers [east, north, up] in m, got 2 items
name: bad
duration: 10.0
safe_distance: 60.0
aircraft:
  - id: A
    position: [0, 3248]
    heading: 0
    speed: 80
  - id: B
    position: [0, 1200, 3248]
    heading: 180
    speed: 80
