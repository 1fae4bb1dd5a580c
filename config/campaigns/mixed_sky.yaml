# The three strategies in a mixed sky: half the aircraft paper UAVs and half Aerosondes (two
# airframes, each with its own envelope and prediction steps), a quarter non-cooperative (no
# datalink, no avoidance), the default link. Judges what the headline cannot: slow, small
# airframes beside fast ones, and aircraft that do nothing. The report's "pairs that avoidance can
# act on" leaves out two non-cooperative aircraft meeting, which no strategy can prevent.
# Flown by tools/make_safety into docs/safety/mixed_sky/ (format: docs/campaigns.md).
name: mixed_sky
seed: 77
encounters: 200
aircraft: [2, 10]
noncooperative_share: 0.25
airframes: {paper_uav: 0.5, aerosonde: 0.5}
families: {convergence: 0.5, ring: 0.1, formations: 0.1, merge: 0.1, overtake: 0.05,
           vertical: 0.05, near_miss: 0.1}
conditions:
  latency: [0.05]        # s
  jitter: [0.01]         # s
  loss: [0.05]
  strategy: [joint, paper, mvp]
