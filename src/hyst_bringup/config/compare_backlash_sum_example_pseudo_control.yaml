# Tuned scenario of the comparison (docs/results/compare.md): controller
# `pseudo_control` on the plant `backlash_sum_example` (example plant of the hysteretic-operator paper: 50 backlash operators, normalised units (docs/models/backlash_sum.md)).
# Written by `hyst_compare --identify` (src/hyst_results/hyst_results/compare/tune.py);
# do not edit by hand. Model files identified on open-loop runs of this plant;
# gains chosen on the tuning reference below ("tuning: reversals 0.3 Hz, 0.4"), which is none of the
# comparison's test references. `hyst_compare` takes the controller values from
# here and sets the reference, channels and command range of each case.
hyst_experiment:
  ros__parameters:
    description: 'Comparison tuning: pseudo_control on backlash_sum_example, tuning:
      reversals 0.3 Hz, 0.4'
    clock_mode: lockstep
    launch_mode: composed
    executor: events
    tracking_reference: /controller/internals:ref_displacement
    tracking_output: /bench/truth:true_displacement
    tracking_unit: m
    timeout_s: 600.0
hyst_plant:
  ros__parameters:
    plant: hysteretic_stage
    sample_time_s: 0.001
    duration_s: 10.0
    delay_samples: 1
    seed: 0
    noise_enabled: false
    amplifier:
      command_min_v: -5.0
      command_max_v: 5.0
      gain: 1.0
      lag_enabled: false
    creep:
      gains:
      - 0.0
      time_constants_s:
      - 1.0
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
    v_offset: 0.0
    velocity_filter_hz: 100.0
    law_gains:
      lambda_: 80.0
      k_gain: 200.0
      b_hat: 157.91367041742973
    estimator:
      enabled: true
      model_file: ''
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
      kp: 300.0
      ki: 10000.0
      kd: 3.0
    sample_time_s: 0.001
    io:
      sensor_channel: displacement
      command_channel: drive_voltage
      command_min: -5.0
      command_max: 5.0
    reference:
      kind: reversals
      offset: 0.0
      amplitude: 0.4
      frequency_hz: 0.3
