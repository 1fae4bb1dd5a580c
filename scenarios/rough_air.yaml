# The paper's four-aircraft geometry (four_aircraft.yaml, Table 7) in the sky as it is: a 10 m/s
# crosswind from the west with moderate Dryden turbulence and one 1-cosine gust, ADS-B-like
# surveillance (1 Hz reports, 15 m and 1 m/s errors, tracked), GNSS-like own navigation error,
# and C's true airframe heavier and draggier than the nominal its agent predicts with.
# Every aircraft drifts east with the wind at the same rate, so the geometry of the encounter is
# the paper's: A-C and B-D meet head-on near t = 5 s without avoidance.
name: rough_air
description: >-
  four_aircraft's two formations meeting head-on, in a 10 m/s crosswind with moderate
  turbulence, a gust, 1 Hz noisy surveillance, navigation error and one mismatched airframe.
duration: 10.0
safe_distance: 60.0
dsd: 19.2
wind:
  speed: 10.0
  direction: 270
  vertical: 0.0
  turbulence: moderate
  gusts:
    - {t: 3.5, duration: 2.0, speed: 5.0, direction: 0, vertical: 1.0}
surveillance:
  noise: 15.0            # m per axis, each report's position
  velocity_noise: 1.0    # m/s per axis
  rate: 1.0              # Hz, reports
  navigation_noise: 3.0  # m per axis, each aircraft's own position
aircraft:
  - {id: A, type: paper_uav, position: [0, -400, 3048], heading: 0, speed: 80, pitch: 3}
  - {id: B, type: paper_uav, position: [70, -400, 3048], heading: 0, speed: 80, pitch: 3}
  - id: C
    type: paper_uav
    position: [0, 400, 3048]
    heading: 180
    speed: 80
    pitch: 5
    mismatch: {mass: 0.1, thrust: -0.1, drag: 0.15, lift: -0.05}
  - {id: D, type: paper_uav, position: [70, 400, 3048], heading: 180, speed: 80, pitch: 3}
