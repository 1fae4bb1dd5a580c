# Two aircraft on parallel tracks 1 km apart: no conflict, so nobody needs to maneuver. The
# datalink attacks (docs/RELIABILITY.md) use it to show what a forged neighbour makes an agent do.
name: parallel
description: >-
  A and B fly east side by side, 1000 m apart, at 3000 m and 70 m/s; they never come closer.
duration: 12.0
safe_distance: 42.0
aircraft:
  - {id: A, type: paper_uav, position: [0, 0, 3000], heading: 90, speed: 70, climb_rate: 0}
  - {id: B, type: paper_uav, position: [0, 1000, 3000], heading: 90, speed: 70, climb_rate: 0}
