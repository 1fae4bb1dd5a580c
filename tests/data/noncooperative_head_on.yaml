# Head-on with an intruder that has no datalink and flies its plan: A must avoid it alone.
name: noncooperative_head_on
duration: 12.0
safe_distance: 60.0
dsd: 19.2
aircraft:
  - {id: A, position: [0, 0, 3248], heading: 0, speed: 80}
  - {id: X, position: [10, 1200, 3248], heading: 180, speed: 80, cooperative: false}
