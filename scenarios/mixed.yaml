# A heterogeneous swarm: two of the paper's UAV (10.4 m span, 60 m/s) meet head-on over the
# point where two Aerosondes (2.9 m span, 25 m/s, Beard and McLain's) cross, 10 m apart in
# height. Straight lines bring all four within a few metres of (0, 0, 1500) at t = 8 s.
name: mixed
description: >-
  Two paper UAVs head-on north-south at 60 m/s and two Aerosondes crossing east-west at 25 m/s,
  all over one point at 1500 m at t = 8 s.
duration: 14.0
safe_distance: 30.0
aircraft:
  - {id: A, type: paper_uav, position: [0, -480, 1500], heading: 0, speed: 60}
  - {id: B, type: paper_uav, position: [5, 480, 1500], heading: 180, speed: 60}
  - {id: C, type: aerosonde, position: [-200, 0, 1505], heading: 90, speed: 25}
  - {id: D, type: aerosonde, position: [200, 3, 1495], heading: 270, speed: 25}
