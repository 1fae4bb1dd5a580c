# expect: duration: must be > 0, got -5
# expect: aircraft[0].heading: must be a number, got 'north' (a string)
# expect: aircraft[1].speed: required key is missing
# expect: aircraft[1].wingspan: unknown key
# expect: datalink.loss: must be between 0 and 1
name: several_problems
duration: -5
safe_distance: 60
datalink: {loss: 2}
aircraft:
  - id: A
    position: [0, 0, 3248]
    heading: north
    speed: 80
  - id: B
    position: [0, 1200, 3248]
    heading: 180
    wingspan: 10.4
