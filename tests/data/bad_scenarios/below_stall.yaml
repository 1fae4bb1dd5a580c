# expect: aircraft[1].speed: 20 m/s is below the stall speed of paper_uav at 3248 m (33.4 m/s at 1 g)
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
    heading: 180
    speed: 20
