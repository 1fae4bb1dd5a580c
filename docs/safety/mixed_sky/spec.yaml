name: mixed_sky
seed: 77
encounters: 200
aircraft:
- 2
- 10
noncooperative_share: 0.25
airframes:
  paper_uav: 0.5
  aerosonde: 0.5
families:
  convergence: 0.5
  ring: 0.1
  formations: 0.1
  merge: 0.1
  overtake: 0.05
  vertical: 0.05
  near_miss: 0.1
conditions:
  latency:
  - 0.05
  jitter:
  - 0.01
  loss:
  - 0.05
  strategy:
  - joint
  - paper
  - mvp
