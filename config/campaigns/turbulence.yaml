# The joint strategy (the default) in calm air and in light, moderate and severe Dryden
# turbulence, with the default link (50 ms, 10 ms jitter, 5 % loss). Each encounter flies every
# level with avoidance and as its own baseline (the turbulence moves the baseline too).
# Flown into docs/safety/turbulence/ (format: docs/campaigns.md); docs/SAFETY.md reads it.
name: turbulence
seed: 2028
encounters: 400
aircraft: [2, 8]
families: {convergence: 0.5, ring: 0.1, formations: 0.1, merge: 0.1, overtake: 0.05,
           vertical: 0.05, near_miss: 0.1}
conditions:
  latency: [0.05]        # s
  jitter: [0.01]         # s
  loss: [0.05]
  turbulence: [none, light, moderate, severe]
  strategy: [joint]
