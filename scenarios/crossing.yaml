# The paper's crossing scenario: section 8.3, Table 5 (Wan, Tang and Lao).
# Paper positions (x north, y east, z alt) are written here in ENU as [y, x, z]; the attitude triple
# is (pitch, heading, roll) in degrees; the speed triple is (speed along the heading, lateral,
# climb rate) in m/s. The table (A heading 90, east; B heading 0, north) is followed, not the
# text's "A from north to south, B from west to east": the tracks cross at east 0, north 600.
# Straight-line closest approach (no avoidance): A-B 0 m at t = 600 m / 80 m/s = 7.5 s.
# Paper's result with avoidance: activation at 4.8 s, minimum distance 65 m.
name: crossing
description: >-
  Paper section 8.3 / Table 5: A flies east and B flies north at 3280 m; both reach the crossing
  point 600 m ahead at the same time.
duration: 12.0
safe_distance: 60.0
dsd: 19.2               # m: 60 - 2 x 10.4 (spans) - 2 x 10 (position lag), ALGORITHM.md
aircraft:
  - id: A
    type: paper_uav
    position: [-600, 600, 3280]  # paper (600, -600, 3280)
    heading: 90
    speed: 80
    climb_rate: 0
    pitch: 5
    bank: 0
  - id: B
    type: paper_uav
    position: [0, 0, 3280]       # paper (0, 0, 3280)
    heading: 0
    speed: 80
    climb_rate: 0
    pitch: 5
    bank: 0
