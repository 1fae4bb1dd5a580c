# The paper's formation scenario: section 8.2, Table 4 (Wan, Tang and Lao).
# Paper positions (x north, y east, z alt) are written here in ENU as [y, x, z]; the attitude triple
# is (pitch, heading, roll) in degrees; the speed triple is (speed along the heading, lateral,
# climb rate) in m/s. A flies 120 m east of B; at 3 s A turns 45 deg toward B (heading 0 -> 315).
# Straight-line closest approach (no avoidance, instant turn at 3 s): A-B 45.9 m at t = 4.81 s.
# Paper's result with avoidance: activation at 5 s, minimum distance 67 m.
name: formation
description: >-
  Paper section 8.2 / Table 4: A and B fly north side by side, 120 m apart, at 3248 m; at 3 s the
  formation breaks and A turns 45 deg toward B.
duration: 12.0
safe_distance: 60.0
dsd: 19.2               # m: 60 - 2 x 10.4 (spans) - 2 x 10 (position lag), ALGORITHM.md
aircraft:
  - id: A
    type: paper_uav
    position: [120, 0, 3248]    # paper (0, 120, 3248)
    heading: 0
    speed: 80
    climb_rate: 0
    pitch: 5
    bank: 0
    events:
      - {t: 3.0, heading: 315}  # the formation breaks: 45 deg toward B, which is to the west
  - id: B
    type: paper_uav
    position: [0, 0, 3248]      # paper (0, 0, 3248)
    heading: 0
    speed: 80
    climb_rate: 0
    pitch: 5
    bank: 0
