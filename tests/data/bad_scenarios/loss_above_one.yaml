# expect: datalink.loss: must be between 0 and 1 (a probability), got 1.5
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
    speed: 80
datalink:
  loss: 1.5
