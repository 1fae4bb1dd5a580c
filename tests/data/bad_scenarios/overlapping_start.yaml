# expect: aircraft[1].position: 5.0 m from aircraft[0] (A), closer than one wing span (10.4 m)
name: bad
duration: 10.0
safe_distance: 60.0
aircraft:
  - id: A
    position: [0, 0, 3248]
    heading: 0
    speed: 80
  - id: B
    position: [3, 4, 3248]
    heading: 180
    speed: 80
