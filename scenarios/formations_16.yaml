# Two eight-ship formations meeting head-on (16 aircraft): the coordination and scale issues'
# dense case. North formation: N0..N7 in line abreast 80 m apart at y = 0, flying north; south
# formation: S0..S7 offset 20 m east, starting 1500 m north, flying south. At 70 m/s each, the
# straight-line closest approach is 20 m (each N with its S) at t = 10.7 s.
name: formations_16
description: >-
  Two line-abreast formations of eight, 80 m between wingmen, meeting head-on with a 20 m lateral
  offset: every aircraft has a head-on conflict and close neighbours on both sides.
duration: 14.0
safe_distance: 42.0
dsd: 1.2               # m: 42 - 2 x 10.4 (spans) - 2 x 10 (position lag), as four_aircraft
aircraft:
  - {id: N0, type: paper_uav, position: [0, 0, 3000], heading: 0, speed: 70, climb_rate: 0}
  - {id: N1, type: paper_uav, position: [80, 0, 3000], heading: 0, speed: 70, climb_rate: 0}
  - {id: N2, type: paper_uav, position: [160, 0, 3000], heading: 0, speed: 70, climb_rate: 0}
  - {id: N3, type: paper_uav, position: [240, 0, 3000], heading: 0, speed: 70, climb_rate: 0}
  - {id: N4, type: paper_uav, position: [320, 0, 3000], heading: 0, speed: 70, climb_rate: 0}
  - {id: N5, type: paper_uav, position: [400, 0, 3000], heading: 0, speed: 70, climb_rate: 0}
  - {id: N6, type: paper_uav, position: [480, 0, 3000], heading: 0, speed: 70, climb_rate: 0}
  - {id: N7, type: paper_uav, position: [560, 0, 3000], heading: 0, speed: 70, climb_rate: 0}
  - {id: S0, type: paper_uav, position: [20, 1500, 3000], heading: 180, speed: 70, climb_rate: 0}
  - {id: S1, type: paper_uav, position: [100, 1500, 3000], heading: 180, speed: 70, climb_rate: 0}
  - {id: S2, type: paper_uav, position: [180, 1500, 3000], heading: 180, speed: 70, climb_rate: 0}
  - {id: S3, type: paper_uav, position: [260, 1500, 3000], heading: 180, speed: 70, climb_rate: 0}
  - {id: S4, type: paper_uav, position: [340, 1500, 3000], heading: 180, speed: 70, climb_rate: 0}
  - {id: S5, type: paper_uav, position: [420, 1500, 3000], heading: 180, speed: 70, climb_rate: 0}
  - {id: S6, type: paper_uav, position: [500, 1500, 3000], heading: 180, speed: 70, climb_rate: 0}
  - {id: S7, type: paper_uav, position: [580, 1500, 3000], heading: 180, speed: 70, climb_rate: 0}
