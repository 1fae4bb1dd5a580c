# The headline campaign flown by the joint strategy (the default), beside paper and mvp.
# Flown by tools/make_safety into docs/safety/headline_joint/ (format: docs/campaigns.md).
name: headline_joint
seed: 2026
encounters: 10000
aircraft: [2, 16]
families: {convergence: 0.5, ring: 0.1, formations: 0.1, merge: 0.1, overtake: 0.05,
           vertical: 0.05, near_miss: 0.1}
conditions:
  latency: [0.05]        # s
  jitter: [0.01]         # s
  loss: [0.05]
  strategy: [joint]
