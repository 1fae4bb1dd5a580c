# docs/SAFETY.md's headline campaign: every family, 2 to 16 aircraft, the default link, flown
# by the paper's strategy (headline_joint.yaml and headline_mvp.yaml fly the same encounters).
# Flown by tools/make_safety into docs/safety/headline/ (format: docs/campaigns.md).
name: headline
seed: 2026
encounters: 10000
aircraft: [2, 16]
families: {convergence: 0.5, ring: 0.1, formations: 0.1, merge: 0.1, overtake: 0.05,
           vertical: 0.05, near_miss: 0.1}
conditions:
  latency: [0.05]        # s
  jitter: [0.01]         # s
  loss: [0.05]
  strategy: [paper]
