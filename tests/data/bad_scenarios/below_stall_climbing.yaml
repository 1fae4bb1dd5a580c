# expect: aircraft[0].speed: airspeed 31.6 m/s (speed 30 m/s, climb_rate 10 m/s) is below the stall speed
name: bad
duration: 10.0
safe_distance: 60.0
aircraft:
  - id: A
    position: [0, 0, 3248]
    heading: 0
    speed: 30
    climb_rate: 10
  - id: B
    position: [0, 1200, 3248]
    heading: 180
    speed: 80
