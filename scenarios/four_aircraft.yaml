# The paper's four-aircraft-formation scenario: section 8.5, Table 7 (Wan, Tang and Lao).
# Paper positions (x north, y east, z alt) are written here in ENU as [y, x, z]; the attitude triple
# is (pitch, heading, roll) in degrees; the speed triple is (speed along the heading, lateral,
# climb rate) in m/s. C's pitch of 5 deg (the others 3 deg) is the table's.
# Straight-line closest approach (no avoidance): A-C and B-D 0 m at t = 800 m / 160 m/s = 5 s
# (A-D and B-C 70 m at 5 s; A-B and C-D stay 70 m apart).
# Paper's result with avoidance: activation at 3 s, smallest pair distance 63.3 m (A-C, Table 9).
name: four_aircraft
description: >-
  Paper section 8.5 / Table 7: formation A, B flies north and formation C, D flies south on the
  same two tracks, 70 m apart, at 3048 m.
duration: 10.0
safe_distance: 60.0
dsd: 19.2               # m: 60 - 2 x 10.4 (spans) - 2 x 10 (position lag), ALGORITHM.md
aircraft:
  - id: A
    type: paper_uav
    position: [0, -400, 3048]   # paper (-400, 0, 3048)
    heading: 0
    speed: 80
    climb_rate: 0
    pitch: 3
    bank: 0
  - id: B
    type: paper_uav
    position: [70, -400, 3048]  # paper (-400, 70, 3048)
    heading: 0
    speed: 80
    climb_rate: 0
    pitch: 3
    bank: 0
  - id: C
    type: paper_uav
    position: [0, 400, 3048]    # paper (400, 0, 3048)
    heading: 180
    speed: 80
    climb_rate: 0
    pitch: 5
    bank: 0
  - id: D
    type: paper_uav
    position: [70, 400, 3048]   # paper (400, 70, 3048)
    heading: 180
    speed: 80
    climb_rate: 0
    pitch: 3
    bank: 0
