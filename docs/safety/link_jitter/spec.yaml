name: link_jitter
seed: 2027
encounters: 500
aircraft:
- 2
- 16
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
  - 0.25
  jitter:
  - 0.05
  loss:
  - 0.1
  strategy:
  - joint
  - paper
