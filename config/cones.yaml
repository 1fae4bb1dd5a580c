# The cones (UD = a dt^2 + b dt, m) strategies other than paper fly in each
# turbulence level, measured by tools/calibrate_cones (docs/physics.md, "Cones that
# are earned"). Regenerate with the command in `measured`; do not edit by hand.
quantile: 0.99
cones:
  none:
    a: 0.425
    b: 1.19
  light:
    a: 0.8836
    b: 1.19
  moderate:
    a: 1.5049
    b: 1.19
  severe:
    a: 3.2832
    b: 1.772
measured: tools/calibrate_cones --samples-per-sky 960 --quantile 0.99 --seed 1
