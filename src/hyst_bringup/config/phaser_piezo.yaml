# Constant and variable phaser (Cruz-Hernandez and Hayward) on the piezo
# nanopositioning stage of the LS-SVM paper (piezo_stage_characterise.yaml:
# hysteretic_stage, Prandtl-Ishlinskii hysteresis, 0-35 um over -20 .. 120 V,
# 2100 Hz resonance, 0.1 nm resolution, 2 ms sampling). The loop: nominal
# inverse static gain feedforward of the reference plus an incremental PID,
# their sum through the phaser (phaser.mode: constant | variable | off) in
# front of the plant; the variable phaser takes its magnitude from the
# feedforward's half swing at its last reversal (amplitude_source: reversal,
# magnitude_of: feedforward; the paper's instantaneous |u| is
# amplitude_source: instantaneous, magnitude_of: input). PID: the incremental
# PID's defaults for this stage (about 10 Hz crossover). The phasers come from `hyst_design_phaser` (model file
# models/phaser_piezo.npz, design in docs/results/phaser_design.md).
# Reference: 1 Hz sine about 17.5 um whose amplitude steps through 2, 6, 10
# and 14 um, two periods each (8 s, after 1 s at the offset to settle): minor
# loops of several sizes.
hyst_experiment:
  ros__parameters:
    description: "Piezo stage: phaser (constant | variable) + incremental PID, stepped sine"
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
    sample_time_s: 0.002
    duration_s: 9.0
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
    controller: phaser
    sample_time_s: 0.002
    feedforward: true
    phaser:
      mode: variable
      model_file: "package://hyst_bringup/models/phaser_piezo.npz"
      amplitude_source: reversal
      magnitude_of: feedforward
    pid:
      kp: 2.0e+05
      ki: 1.5e+08
      kd: 0.0
    reference:
      kind: stepped_sine
      offset: 1.75e-05
      frequency_hz: 1.0
      amplitudes: [2.0e-06, 6.0e-06, 1.0e-05, 1.4e-05]
      periods_per_amplitude: 2
      start_s: 1.0
    io:
      sensor_channel: displacement
      command_channel: drive_voltage
      command_min: -20.0
      command_max: 120.0
