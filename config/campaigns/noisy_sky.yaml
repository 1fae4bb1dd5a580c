# joint and mvp under noisy surveillance and steady wind, each cell beside its own baseline:
# judges the liar check's noise allowance (honest aircraft must not be caught) and mvp's wind
# triangle on a campaign rather than on rough_air alone. Default link (50 ms, 10 ms, 5 %).
# Flown into docs/safety/noisy_sky/ (format: docs/campaigns.md); docs/SAFETY.md reads it.
name: noisy_sky
seed: 2029
encounters: 200
aircraft: [2, 8]
families: {convergence: 0.5, ring: 0.1, formations: 0.1, merge: 0.1, overtake: 0.05,
           vertical: 0.05, near_miss: 0.1}
conditions:
  latency: [0.05]           # s
  jitter: [0.01]            # s
  loss: [0.05]
  surveillance_noise: [0.0, 15.0]   # m
  wind: [0.0, 15.0]                 # m/s
  strategy: [joint, mvp]
