# expect: aircraft[0].events[0].t: must be in [0, duration = 10] s, got -1
name: bad
duration: 10.0
safe_distance: 60.0
aircraft:
  - id: A
    position: [0, 0, 3248]
    heading: 0
    speed: 80
    events:
      - {t: -1, heading: 90}
  - id: B
    position: [0, 1200, 3248]
    heading: 180
    speed: 80
