# Constant and variable phaser (Cruz-Hernandez and Hayward) on the example
# plant of the hysteretic-operator paper as the bench models it
# (backlash_sum_example.yaml: 50 backlash operators with dead-bands over
# [0.02, 1], 2 Hz / zeta 0.7 second-order lag, normalised units). Phasers
# from `hyst_design_phaser --scenario backlash_sum_example --amplitudes 0.05
# 0.1 0.2 0.3 0.45 0.6 --centre 0 --frequency 0.25 --band 0.02 5 --out
# src/hyst_bringup/models/phaser_backlash.npz` (docs/results/phaser_design_backlash.md;
# the lag there includes the plant's dynamics at 0.25 Hz). The loop: the
# incremental PID through the phaser, no feedforward (the plant's first-harmonic
# gain changes tenfold with the amplitude, 0.045 .. 0.63, so a static inverse
# gain overdrives it); PID gains: kp and ki of the PID tuned on this plant in
# hyst_results_pseudo_phaser, without its derivative (the phaser is the lead).
# Reference: y_d = 0.1 pi (sin 2t - cos t), 20 s.
hyst_experiment:
  ros__parameters:
    description: "Backlash-sum example plant: phaser (constant | variable) + incremental PID"
    clock_mode: lockstep
    launch_mode: composed
    executor: events
    tracking_reference: "/controller/internals:ref_displacement"
    tracking_output: "/bench/sensors:displacement"
    tracking_unit: m
    timeout_s: 600.0

hyst_plant:
  ros__parameters:
    plant: hysteretic_stage
    sample_time_s: 0.001
    duration_s: 20.0
    delay_samples: 1
    seed: 0
    noise_enabled: false
    amplifier:
      command_min_v: -5.0
      command_max_v: 5.0
      gain: 1.0
      lag_enabled: false
    creep:  # no creep: the example plant is the backlash sum alone
      gains: [0.0]
      time_constants_s: [1.0]
    hysteresis:
      model: backlash_sum
      backlash_sum:
        n_operators: 50
        width_min: 0.02
        width_max: 1.0
        total_weight: 1.0
    stage:
      scaling: gain
      gain_m_per_v: 1.0
      offset_m: 0.0
    dynamics:
      natural_frequency_hz: 2.0
      damping_ratio: 0.7
    sensor:
      bandwidth_hz: 1000.0
      noise_std_m: 0.0
      resolution_m: 0.0

hyst_controller:
  ros__parameters:
    controller: phaser
    sample_time_s: 0.001
    feedforward: false
    phaser:
      mode: variable
      model_file: "package://hyst_bringup/models/phaser_backlash.npz"
      amplitude_source: reversal
      magnitude_of: feedforward
    pid:
      kp: 10.0
      ki: 100.0
      kd: 0.0
    reference:
      kind: sin_minus_cos
      offset: 0.0
      amplitude: 0.3141592653589793
      frequency_hz: 0.15915494309189535
      start_s: 0.0
    io:
      sensor_channel: displacement
      command_channel: drive_voltage
      command_min: -5.0
      command_max: 5.0
