# PID-LSSVM tracking on the piezo nanopositioning stage of the LS-SVM paper
# (Baziyad et al. 2022, Actuators 11, 324): plant `hysteretic_stage` with the
# piezo preset of piezo_stage_characterise.yaml (0-35 um over -20 .. 120 V,
# 2100 Hz resonance, 0.1 nm resolution, Preisach hysteresis plus creep, 2 ms
# sampling); controller `lssvm_loop`: inverse LS-SVM feedforward (55 stop
# operators, RBF kernel, gamma and sigma2 by PSO; model file written by
# `hyst_identify_lssvm`) plus the pid feedback (loop law: rst | pid | none,
# compensation: lssvm | none). Reference: a 1 Hz sine around 17.5 um whose
# amplitude steps through 5, 10 and 15 um, two periods each (6 s). The stop
# memory runs on the measured displacement (memory_input). The gains (pid.*,
# rst.*) are tuned on the bench by `hyst_results_lssvm --write-scenarios`
# (docs/results/lssvm_rst.md).
# The other law: piezo_rst_lssvm.yaml (or --set hyst_controller.law=rst).
hyst_experiment:
  ros__parameters:
    description: "Piezo stage: PID-LSSVM tracking of a stepped-amplitude 1 Hz sine"
    clock_mode: lockstep
    launch_mode: composed
    executor: events
    tracking_reference: "/controller/internals:ref_displacement"
    tracking_output: "/bench/truth:true_displacement"
    tracking_unit: m
    timeout_s: 600.0

hyst_plant:
  ros__parameters:
    plant: hysteretic_stage
    sample_time_s: 0.002
    duration_s: 6.0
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
      gains: [0.02, 0.02, 0.02, 0.02]
      time_constants_s: [0.1, 1.0, 10.0, 100.0]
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
    controller: lssvm_loop
    sample_time_s: 0.002
    law: pid
    compensation: lssvm
    memory_input: measurement
    model_file: "package://hyst_bringup/models/piezo_lssvm_inverse.npz"
    plant_model_file: "package://hyst_bringup/models/piezo_linear_plant.npz"
    feedforward_lead_samples: 2
    io:
      sensor_channel: displacement
      command_channel: drive_voltage
      command_min: -20.0
      command_max: 120.0
    pid:  # tuned by hyst_results_lssvm --write-scenarios
      kp: 300000.0
      ki: 1000000000.0
      kd: 0.0
    rst:  # tuned by hyst_results_lssvm --write-scenarios
      natural_frequency_hz: 70.0
      damping: 0.9
    reference:
      kind: stepped_sine
      offset: 1.75e-05
      frequency_hz: 1.0
      amplitudes: [5.0e-06, 1.0e-05, 1.5e-05]
      periods_per_amplitude: 2
      start_s: 0.0
