# Pseudo-control with a neural estimator of the residual (hysteretic-operator
# paper, section 4 and example 2) on the paper's example plant as the bench
# models it (backlash_sum_example.yaml: hysteresis = sum of 50 backlash
# operators with dead-bands over [0.02, 1], then a 2 Hz, zeta 0.7 second-order
# lag of unit static gain; normalised units, 1 V = 1 unit of v, 1 m = 1 unit
# of y), tracking y_d = 0.1 pi (sin 2t - cos t) for 20 s.
# Paper values: lambda = 2, K = 200, k = 0.001, gamma = 0.1, F = 8 I, R = 5 I,
# 35 hidden units. f_hat(x, v) = b_hat v with b_hat = (2 pi 2 Hz)^2 = 157.91 /s^2,
# the plant's input gain (the paper: f_hat = v on its own plant).
# law: pid runs the paper's comparison PID, its gains 22, 1, 13 divided by
# b_hat (the same closed-loop polynomial on the input-gain-normalised plant).
# estimator.enabled: false gives the pseudo-control without the estimator;
# estimator.model_file: package://hyst_bringup/models/residual_nn_example.npz
# starts it from offline weights (hyst_identify_residual, trained on other
# references). Results: docs/results/pseudo_control_phaser.md.
hyst_experiment:
  ros__parameters:
    description: "Pseudo-control with neural residual estimator, backlash-sum example plant"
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
    controller: pseudo_control
    sample_time_s: 0.001
    law: pseudo_control
    v_offset: 0.0
    velocity_filter_hz: 100.0
    law_gains:
      lambda_: 2.0
      k_gain: 200.0
      b_hat: 157.91367041742973
    estimator:
      enabled: true
      model_file: ""
      hidden: 35
      rate_w: 8.0
      rate_v: 5.0
      leakage: 0.001
      init_scale: 1.0
      seed: 0
      y_scale: 1.0
      v_scale: 1.0
    robust:
      enabled: true
      gamma: 0.1
      boundary: 0.001
    pid:
      kp: 0.13931594287101434
      ki: 0.006332542857773379
      kd: 0.08232305715105393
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
