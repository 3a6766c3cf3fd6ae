# LATM closed loop, twenty steps each held 5 s (ja_nn paper, section 4.2 and
# fig. 6b): PI with anti-windup plus the inverse-hysteresis feedforward, at
# the nominal dispersion of 25 mA and the nominal Kp
# (hyst_controller.pi.kp_factor: 0.5, 1 or 1.5 in the paper). The levels are
# the controller's default `reference.step_levels_rad` (within +-16 deg),
# after 10 ms at zero (so that the first level is a step too).
hyst_experiment:
  ros__parameters:
    description: "LATM closed loop: twenty steps of 5 s, PI + inverse feedforward"
    analysis: latm_steps
    clock_mode: lockstep
    launch_mode: composed
    executor: events
    tracking_reference: "/controller/internals:ref_angle"
    tracking_output: "/bench/sensors:encoder_angle"
    tracking_unit: rad
    timeout_s: 3600.0

hyst_plant:
  ros__parameters:
    plant: latm
    sample_time_s: 0.0001
    duration_s: 100.01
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
    pi:
      kp_factor: 1.0
    reference:
      kind: steps
      hold_s: 5.0
      start_s: 0.01
