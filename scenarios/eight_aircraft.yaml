# The paper's eight-aircraft-formation scenario: section 8.6, Table 10 (Wan, Tang and Lao).
# Paper positions (x north, y east, z alt) are written here in ENU as [y, x, z]; the attitude triple
# is (pitch, heading, roll) in degrees; the speed triple is (speed along the heading, lateral,
# climb rate) in m/s: (58.2, 0, 14.6) is a 14 deg climb at 60 m/s. The second formation is
# E, F, G, H as the table says (the text's "C, D, E, F" is a typo, ALGORITHM.md).
# Straight-line closest approach (no avoidance): D-G 15.8 m at t = 1600 m / 116.4 m/s = 13.75 s
# (then B-F 25.5 m, C-H 28.3 m, A-E 29.2 m, all at 13.75 s).
# Paper's result with avoidance: activations from 9.4 s, smallest pair distance 44.5 m (A-E,
# Table 12) against the 42 m safe distance.
name: eight_aircraft
description: >-
  Paper section 8.6 / Table 10: formation A, B, C, D climbs north and formation E, F, G, H climbs
  south, meeting head-on in a narrow space near 4200 m; safe distance 42 m.
duration: 20.0
safe_distance: 42.0     # m, the paper's reduced safe distance for this dense scenario
dsd: 1.2                # m: 42 - 2 x 10.4 (spans) - 2 x 10 (position lag), ALGORITHM.md
aircraft:
  - id: A
    type: paper_uav
    position: [50, -800, 4015]   # paper (-800, 50, 4015)
    heading: 0
    speed: 58.2
    climb_rate: 14.6
    pitch: 14.1
    bank: 0
  - id: B
    type: paper_uav
    position: [-40, -800, 4005]  # paper (-800, -40, 4005)
    heading: 0
    speed: 58.2
    climb_rate: 14.6
    pitch: 14.1
    bank: 0
  - id: C
    type: paper_uav
    position: [10, -800, 3935]   # paper (-800, 10, 3935)
    heading: 0
    speed: 58.2
    climb_rate: 14.5
    pitch: 14.0
    bank: 0
  - id: D
    type: paper_uav
    position: [5, -800, 4060]    # paper (-800, 5, 4060)
    heading: 0
    speed: 58.2
    climb_rate: 14.7
    pitch: 14.2
    bank: 0
  - id: E
    type: paper_uav
    position: [75, 800, 4000]    # paper (800, 75, 4000)
    heading: 180
    speed: 58.2
    climb_rate: 14.6
    pitch: 14.1
    bank: 0
  - id: F
    type: paper_uav
    position: [-65, 800, 4000]   # paper (800, -65, 4000)
    heading: 180
    speed: 58.2
    climb_rate: 14.6
    pitch: 14.1
    bank: 0
  - id: G
    type: paper_uav
    position: [-10, 800, 4055]   # paper (800, -10, 4055)
    heading: 180
    speed: 58.2
    climb_rate: 14.7
    pitch: 14.2
    bank: 0
  - id: H
    type: paper_uav
    position: [-10, 800, 3955]   # paper (800, -10, 3955)
    heading: 180
    speed: 58.2
    climb_rate: 14.5
    pitch: 14.2
    bank: 0
