# LATM closed loop, sine of varying amplitude (ja_nn paper, section 4.1 and
# fig. 6a): PI with anti-windup plus the inverse-hysteresis feedforward
# (hyst_controller.feedforward: none | ja | nn), 1 Hz, amplitudes 4, 8, 12
# and 16 deg, two periods each (8 s), at the nominal dispersion of 25 mA.
# `hyst_sweep` runs it over frequencies, dispersions and both feedforwards
# through the batch path; this file is for single runs through the graph.
hyst_experiment:
  ros__parameters:
    description: "LATM closed loop: stepped-amplitude sine, PI + inverse feedforward"
    analysis: latm_sine
    clock_mode: lockstep
    launch_mode: composed
    executor: events
    tracking_reference: "/controller/internals:ref_angle"
    tracking_output: "/bench/sensors:encoder_angle"
    tracking_unit: rad
    timeout_s: 1800.0

hyst_plant:
  ros__parameters:
    plant: latm
    sample_time_s: 0.0001
    duration_s: 8.0
    delay_samples: 1
    seed: 0
    noise_enabled: true
    backlash:
      width_a: 0.025

hyst_controller:
  ros__parameters:
    controller: latm_pi
    sample_time_s: 0.0001
    feedforward: nn
    reference:
      kind: sine
      frequency_hz: 1.0
      amplitudes_rad: [0.06981317007977318, 0.13962634015954636, 0.20943951023931956, 0.2792526803190927]
      periods_per_amplitude: 2
      start_s: 0.0
