# Robustness of the MNN force tracking (liu2014 example 1, scenario
# reluctance_force_tracking with the MNN compensator) over plant tolerances:
# 20 seeded random plants, each with l1, l2 (hysteresis), k (actuator force
# constant) and the amplifier gain drawn uniformly within +-20 % of the
# scenario's values, and its own noise seed (the plant's index). The
# controller keeps its nominal model. docs/results/studies.md reports the
# share of plants that keep the project's goal, at most 0.05 N after the
# learning transient (hyst_results_studies).
study: mnn_robustness
description: "MNN force tracking over +-20 % of l1, l2, k and the amplifier gain, 20 plants"
metrics: force_tracking
scenario: reluctance_force_tracking
set:
  hyst_controller.compensation: mnn
samples:
  count: 20
  seed: 19
  seed_parameter: hyst_plant.seed
  ranges:
    hyst_plant.hysteresis.l1: {relative: 0.2}
    hyst_plant.hysteresis.l2: {relative: 0.2}
    hyst_plant.actuator.k: {relative: 0.2}
    hyst_plant.amplifier.transconductance_a_per_v: {relative: 0.2}
plots:
  - {metric: max_abs_error_after_transient_n, x: hyst_plant.hysteresis.l1}
  - {metric: max_abs_error_after_transient_n, x: hyst_plant.hysteresis.l2}
  - {metric: max_abs_error_after_transient_n, x: hyst_plant.actuator.k}
  - {metric: max_abs_error_after_transient_n, x: hyst_plant.amplifier.transconductance_a_per_v}
  - {metric: max_abs_error_after_transient_n, x: hyst_plant.actuator.k,
     y: hyst_plant.amplifier.transconductance_a_per_v}
