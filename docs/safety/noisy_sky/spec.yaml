name: noisy_sky
seed: 2029
encounters: 200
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
  surveillance_noise:
  - 0.0
  - 15.0
  wind:
  - 0.0
  - 15.0
  strategy:
  - joint
  - mvp
