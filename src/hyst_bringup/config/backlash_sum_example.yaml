# The example plant of the hysteretic-operator paper (example 2, "a
# nonlinear system with hysteresis"): hysteresis as a sum of N = 50 backlash
# operators with dead-band widths evenly spread over [0.02, 1], all starting
# at zero, driven open loop by the paper's reference signal
# y_d(t) = 0.1 pi (sin 2t - cos t) played as the drive (t in s, w = 1 rad/s).
# Normalised units: 1 V of drive = 1 unit of the paper's v, 1 m of
# displacement = 1 unit of its y. The paper's dynamic equation did not
# survive in its text; the bench puts the hysteresis output through a
# well-damped second-order lag (2 Hz, zeta 0.7) of unit static gain, see
# docs/models/backlash_sum.md for every number and why.
hyst_experiment:
  ros__parameters:
    description: "Backlash-sum example plant (hysteretic-operator paper): open-loop y_d drive"
    clock_mode: lockstep
    launch_mode: composed
    executor: events
    tracking_reference: "/controller/internals:ref_voltage"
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
    controller: open_loop_signal
    sample_time_s: 0.001
    kind: sin_minus_cos
    offset_v: 0.0
    amplitude_v: 0.3141592653589793
    frequency_hz: 0.15915494309189535
    start_s: 0.0
    io:
      sensor_channel: displacement
      command_channel: drive_voltage
      command_min: -5.0
      command_max: 5.0
