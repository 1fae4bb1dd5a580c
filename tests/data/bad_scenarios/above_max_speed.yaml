# expect: aircraft[0].speed: 150 m/s is above the maximum speed of paper_uav (120 m/s)
name: bad
duration: 10.0
safe_distance: 60.0
aircraft:
  - id: A
    position: [0, 0, 3248]
    heading: 0
    speed: 150
  - id: B
    position: [0, 1200, 3248]
    heading: 180
    speed: 80
