# The datalink grid's encounters (link_grid.yaml, the same seed) flown by the mvp strategy.
# mvp sends nothing on the datalink and reads only surveillance, so one condition stands for
# every cell of the grid (docs/SAFETY.md shows it in each).
# Flown by tools/make_safety into docs/safety/link_grid_mvp/ (format: docs/campaigns.md).
name: link_grid_mvp
seed: 2027
encounters: 500
aircraft: [2, 16]
families: {convergence: 0.5, ring: 0.1, formations: 0.1, merge: 0.1, overtake: 0.05,
           vertical: 0.05, near_miss: 0.1}
conditions:
  latency: [0.0]   # s (not read by mvp)
  jitter: [0.0]    # s
  loss: [0.0]
  strategy: [mvp]
