# expect: aircraft[0].type: unknown airframe 'cessna_172'; available: aerosonde, paper_uav
name: bad
duration: 10.0
safe_distance: 60.0
aircraft:
  - id: A
    position: [0, 0, 3248]
    heading: 0
    speed: 80
    type: cessna_172
  - id: B
    position: [0, 1200, 3248]
    heading: 180
    speed: 80
