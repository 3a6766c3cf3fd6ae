# The ja_nn test matrix on the LATM bench: what hyst_sweep runs
# (docs/results/latm.md). Sines of stepped amplitude at each frequency, round(f * 2) periods
# per amplitude (4 periods per amplitude in total: duration 4 periods / f); twenty steps of 5 s at
# each Kp factor; for the JA and the NN feedforward, at every dispersion (backlash width,
# in A) used for the fit and the training, and on the held-out plants.
study: latm_matrix
description: "ja_nn test matrix on the LATM"
metrics: latm_tracking
plots:
  - {metric: tracking_error_rad, x: hyst_plant.backlash.width_a}
  - {metric: rise_time_s, x: hyst_plant.backlash.width_a}
parts:
  - scenario: latm_sine
    labels: {held_out: false}
    set: {hyst_controller.pi.kp_factor: 1.0, hyst_plant.hysteresis.model: preisach}
    grid:
      hyst_plant.backlash.width_a: [0.0, 0.005, 0.01, 0.015, 0.02, 0.025, 0.03, 0.035, 0.04, 0.045, 0.05]
      hyst_controller.feedforward: [ja, nn]
      hyst_controller.reference.frequency_hz, hyst_controller.reference.periods_per_amplitude, hyst_plant.duration_s:
        [[0.5, 1, 8.0], [1.0, 2, 8.0], [2.5, 5, 8.0], [5.0, 10, 8.0], [7.5, 15, 8.0], [10.0, 20, 8.0]]
  - scenario: latm_steps
    labels: {held_out: false}
    set:
      hyst_plant.hysteresis.model: preisach
      hyst_controller.reference.hold_s: 5.0
      hyst_controller.reference.start_s: 0.01
      hyst_plant.duration_s: 100.01
    grid:
      hyst_plant.backlash.width_a: [0.0, 0.005, 0.01, 0.015, 0.02, 0.025, 0.03, 0.035, 0.04, 0.045, 0.05]
      hyst_controller.feedforward: [ja, nn]
      hyst_controller.pi.kp_factor: [0.5, 1.0, 1.5]
  - scenario: latm_sine
    labels: {held_out: true}
    set: {hyst_controller.pi.kp_factor: 1.0, hyst_plant.hysteresis.model: preisach}
    grid:
      hyst_plant.backlash.width_a: [0.0125, 0.0375, 0.06]
      hyst_controller.feedforward: [ja, nn]
      hyst_controller.reference.frequency_hz, hyst_controller.reference.periods_per_amplitude, hyst_plant.duration_s:
        [[0.5, 1, 8.0], [1.0, 2, 8.0], [2.5, 5, 8.0], [5.0, 10, 8.0], [7.5, 15, 8.0], [10.0, 20, 8.0]]
  - scenario: latm_steps
    labels: {held_out: true}
    set:
      hyst_plant.hysteresis.model: preisach
      hyst_controller.reference.hold_s: 5.0
      hyst_controller.reference.start_s: 0.01
      hyst_plant.duration_s: 100.01
    grid:
      hyst_plant.backlash.width_a: [0.0125, 0.0375, 0.06]
      hyst_controller.feedforward: [ja, nn]
      hyst_controller.pi.kp_factor: [0.5, 1.0, 1.5]

  # cross-class cases (issue 17): the sines once more for each compensator on each LATM
  # truth, each truth with the compensators identified on it (the JA truth, the control
  # case, keeps the model files identified on it before issue 17)
  - scenario: latm_sine
    labels: {held_out: false, truth: preisach, cross: true}
    set: {hyst_controller.pi.kp_factor: 1.0, hyst_plant.hysteresis.model: preisach}
    grid:
      hyst_plant.backlash.width_a: [0.0, 0.005, 0.01, 0.015, 0.02, 0.025, 0.03, 0.035, 0.04, 0.045, 0.05]
      hyst_controller.feedforward: [none]
      hyst_controller.reference.frequency_hz, hyst_controller.reference.periods_per_amplitude, hyst_plant.duration_s:
        [[0.5, 1, 8.0], [1.0, 2, 8.0], [2.5, 5, 8.0], [5.0, 10, 8.0], [7.5, 15, 8.0], [10.0, 20, 8.0]]
  - scenario: latm_sine
    labels: {held_out: false, truth: ja, cross: true}
    set: {hyst_controller.pi.kp_factor: 1.0, hyst_plant.hysteresis.model: ja, hyst_controller.ja_model_file: "package://hyst_bringup/models/latm_ja_inverse_ja_truth.npz", hyst_controller.nn_model_file: "package://hyst_bringup/models/latm_nn_inverse_ja_truth.npz"}
    grid:
      hyst_plant.backlash.width_a: [0.0, 0.005, 0.01, 0.015, 0.02, 0.025, 0.03, 0.035, 0.04, 0.045, 0.05]
      hyst_controller.feedforward: [none, ja, nn]
      hyst_controller.reference.frequency_hz, hyst_controller.reference.periods_per_amplitude, hyst_plant.duration_s:
        [[0.5, 1, 8.0], [1.0, 2, 8.0], [2.5, 5, 8.0], [5.0, 10, 8.0], [7.5, 15, 8.0], [10.0, 20, 8.0]]
