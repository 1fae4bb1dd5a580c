# The datalink grid's encounters (link_grid.yaml, the same seed) on a late link with jitter:
# 0.25 s latency, 0.05 s jitter, 10 % loss, flown by joint and by paper (mvp reads no datalink:
# link_grid_mvp.yaml). Flown by tools/make_safety into docs/safety/link_jitter/
# (format: docs/campaigns.md).
name: link_jitter
seed: 2027
encounters: 500
aircraft: [2, 16]
families: {convergence: 0.5, ring: 0.1, formations: 0.1, merge: 0.1, overtake: 0.05,
           vertical: 0.05, near_miss: 0.1}
conditions:
  latency: [0.25]   # s
  jitter: [0.05]    # s
  loss: [0.1]
  strategy: [joint, paper]
