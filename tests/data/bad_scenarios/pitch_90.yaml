# expect: aircraft[0].pitch: must be in (-90, 90) deg, got 90
name: bad
duration: 10.0
safe_distance: 60.0
aircraft:
  - id: A
    position: [0, 0, 3248]
    heading: 0
    speed: 80
    pitch: 90
  - id: B
    position: [0, 1200, 3248]
    heading: 180
    speed: 80
