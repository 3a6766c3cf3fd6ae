# Tuned scenario of the comparison (docs/results/compare.md): controller
# `phaser` on the plant `piezo_preisach_no_creep` (the same stage with the default truth's Preisach hysteresis, no creep (separates creep from the hysteresis class)).
# Written by `hyst_compare --identify` (src/hyst_results/hyst_results/compare/tune.py);
# do not edit by hand. Model files identified on open-loop runs of this plant;
# gains chosen on the tuning reference below ("tuning: reversals 2 Hz, 12 um"), which is none of the
# comparison's test references. `hyst_compare` takes the controller values from
# here and sets the reference, channels and command range of each case.
hyst_experiment:
  ros__parameters:
    description: 'Comparison tuning: phaser on piezo_preisach_no_creep, tuning: reversals
      2 Hz, 12 um'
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
    sample_time_s: 0.002
    duration_s: 3.0
    delay_samples: 1
    seed: 0
    noise_enabled: true
    amplifier:
      command_min_v: -20.0
      command_max_v: 120.0
      gain: 1.0
      lag_enabled: false
    hysteresis:
      model: preisach
    creep:
      gains:
      - 0.0
      time_constants_s:
      - 1.0
    stage:
      scaling: travel
      travel_m: 3.5e-05
    dynamics:
      natural_frequency_hz: 2100.0
      damping_ratio: 0.05
    sensor:
      bandwidth_hz: 3000.0
      noise_std_m: 3.0e-11
      resolution_m: 1.0e-10
hyst_controller:
  ros__parameters:
    controller: phaser
    feedforward: true
    phaser:
      model_file: package://hyst_bringup/models/phaser_piezo_preisach_no_creep.npz
      amplitude_source: reversal
      magnitude_of: feedforward
    pid:
      kp: 300000.0
      ki: 1000000000.0
      kd: 0.0
    sample_time_s: 0.002
    io:
      sensor_channel: displacement
      command_channel: drive_voltage
      command_min: -20.0
      command_max: 120.0
    reference:
      kind: reversals
      offset: 1.75e-05
      amplitude: 1.2e-05
      frequency_hz: 2.0
