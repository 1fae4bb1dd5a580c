# expect: aircraft[0].events[1].t: must be later than events[0].t = 5 s
name: bad
duration: 10.0
safe_distance: 60.0
aircraft:
  - id: A
    position: [0, 0, 3248]
    heading: 0
    speed: 80
    events:
      - {t: 5, heading: 90}
      - {t: 4, heading: 180}
  - id: B
    position: [0, 1200, 3248]
    heading: 180
    speed: 80
