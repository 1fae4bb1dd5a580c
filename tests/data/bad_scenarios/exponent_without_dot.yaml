# expect: duration: must be a number, got '1e1' (a string); write it unquoted, with exponents as 1.0e+3
name: bad
duration: 1e1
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
