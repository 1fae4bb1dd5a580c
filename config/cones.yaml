# The cones (UD = a dt^2 + b dt, m) strategies other than paper fly in each
# turbulence level, measured by tools/calibrate_cones (docs/physics.md, "Cones that
# are earned"). Regenerate with the command in `measured`; do not edit by hand.
quantile: 0.99
cones:
  none:
    a: 0.425
    b: 1.19
  light:
    a: 1.029
    b: 1.7299
  moderate:
    a: 1.6042
    b: 2.4665
  severe:
    a: 4.8925
    b: 6.3771
measured: tools/calibrate_cones --samples-per-sky 960 --quantile 0.99 --seed 1
