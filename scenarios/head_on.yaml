# The paper's head-on scenario: section 8.4, Table 6 (Wan, Tang and Lao).
# Paper positions (x north, y east, z alt) are written here in ENU as [y, x, z]; the attitude triple
# is (pitch, heading, roll) in degrees; the speed triple is (speed along the heading, lateral,
# climb rate) in m/s. A and B start 32 m apart in altitude (3248 and 3280 m), as the table says.
# Straight-line closest approach (no avoidance): A-B 32 m (the altitude difference) at
# t = 1200 m / 160 m/s = 7.5 s.
# Paper's result with avoidance: activation at 5.8 s, minimum distance 62.5 m.
name: head_on
description: >-
  Paper section 8.4 / Table 6: A flies south, B flies north on the same track, 1200 m apart and
  32 m apart in altitude.
duration: 12.0
safe_distance: 60.0
dsd: 19.2               # m: 60 - 2 x 10.4 (spans) - 2 x 10 (position lag), ALGORITHM.md
aircraft:
  - id: A
    type: paper_uav
    position: [0, 1200, 3248]   # paper (1200, 0, 3248)
    heading: 180
    speed: 80
    climb_rate: 0
    pitch: 5
    bank: 0
  - id: B
    type: paper_uav
    position: [0, 0, 3280]      # paper (0, 0, 3280)
    heading: 0
    speed: 80
    climb_rate: 0
    pitch: 5
    bank: 0
