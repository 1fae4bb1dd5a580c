# expect: aircraft[0].id: '1A' is not a valid id
name: bad
duration: 10.0
safe_distance: 60.0
aircraft:
  - id: '1A'
    position: [0, 0, 3248]
    heading: 0
    speed: 80
  - id: B
    position: [0, 1200, 3248]
    heading: 180
    speed: 80
