# The LATM's JA and NN feedforward over a continuous dispersion: 40 backlash
# widths drawn uniformly over 0-60 mA (the matrix of latm_matrix has 0-50 mA
# in 5 mA steps plus three held-out plants; 50-60 mA lies beyond every width
# used for the fit and the training), each run with both feedforwards on the
# 1 Hz stepped-amplitude sine of scenario latm_sine (8 s). docs/results/studies.md
# reports the NN/JA ratio of the mean absolute tracking error per width
# (hyst_results_studies).
study: latm_dispersion
description: "LATM NN/JA tracking error over a continuous 0-60 mA dispersion"
metrics: latm_tracking
scenario: latm_sine
grid:
  hyst_controller.feedforward: [ja, nn]
samples:
  count: 40
  seed: 60
  ranges:
    hyst_plant.backlash.width_a: {low: 0.0, high: 0.06}
plots:
  - {metric: tracking_error_rad, x: hyst_plant.backlash.width_a}
