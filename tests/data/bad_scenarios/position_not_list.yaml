# expect: aircraft[0].position: must be a list of 3 numbers
name: bad
duration: 10.0
safe_distance: 60.0
aircraft:
  - id: A
    position: {x: 0, y: 0, z: 3248}
    heading: 0
    speed: 80
  - id: B
    position: [0, 1200, 3248]
    heading: 180
    speed: 80
