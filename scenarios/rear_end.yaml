# The paper's rear-end scenario: section 8.1, Table 3 (Wan, Tang and Lao).
# Paper positions (x north, y east, z alt) are written here in ENU as [y, x, z]; the table's
# attitude triple is (pitch, heading, roll) in degrees (its second "speed" row is the attitude);
# the speed triple is (speed along the heading, lateral, climb rate) in m/s, lateral 0 throughout.
# Straight-line closest approach (no avoidance): A-B 0 m at t = 240 m / 45 m/s = 5.33 s.
# Paper's result with avoidance: activation at 5 s, minimum distance 67 m.
name: rear_end
description: >-
  Paper section 8.1 / Table 3: A (85 m/s) overtakes B (40 m/s) from behind on the same track,
  both flying north at 3248 m.
duration: 12.0
safe_distance: 60.0
dsd: 19.2               # m: 60 - 2 x 10.4 (spans) - 2 x 10 (position lag), ALGORITHM.md
aircraft:
  - id: A
    type: paper_uav
    position: [0, 0, 3248]      # paper (0, 0, 3248)
    heading: 0
    speed: 85
    climb_rate: 0
    pitch: 5
    bank: 0
  - id: B
    type: paper_uav
    position: [0, 240, 3248]    # paper (240, 0, 3248)
    heading: 0
    speed: 40                   # above the 1 g stall speed at 3248 m (33.4 m/s)
    climb_rate: 0
    pitch: 5
    bank: 0
