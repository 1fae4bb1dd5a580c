name: turbulence
seed: 2028
encounters: 400
aircraft:
- 2
- 8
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
  turbulence:
  - none
  - light
  - moderate
  - severe
  strategy:
  - joint
