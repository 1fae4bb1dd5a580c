# expect: aircraft[0].events[0].heading: must be in [0, 360) deg, got 400
name: bad
duration: 10.0
safe_distance: 60.0
aircraft:
  - id: A
    position: [0, 0, 3248]
    heading: 0
    speed: 80
    events:
      - {t: 3, heading: 400}
  - id: B
    position: [0, 1200, 3248]
    heading: 180
    speed: 80
