# Open-loop characterisation of the piezo nanopositioning stage of the LS-SVM
# paper (Baziyad et al. 2022, Actuators 11, 324; a PI P-752 stage on an E-505
# amplifier, sampled at 2 ms): plant `hysteretic_stage` with its defaults
# (0-35 um travel over the -20 .. 120 V drive range, 2100 Hz resonance,
# 0.1 nm resolution, Preisach hysteresis plus creep; docs/models/piezo.md).
# The drive is a 1 Hz sine around 50 V whose amplitude steps through 20, 40
# and 70 V, two periods each (6 s): minor loops, then the major loop.
# Another hysteresis model: --set hyst_plant.hysteresis.model=bouc_wen (creep off:
# --set hyst_plant.creep.gains=[0.0] --set hyst_plant.creep.time_constants_s=[1.0]).
# The summary's "error" is the sensor's error (true displacement minus the
# reading: resolution, noise, bandwidth): an open-loop run has no reference.
hyst_experiment:
  ros__parameters:
    description: "Piezo stage characterisation: open-loop stepped-amplitude 1 Hz sine"
    clock_mode: lockstep
    launch_mode: composed
    executor: events
    tracking_reference: "/bench/truth:true_displacement"
    tracking_output: "/bench/sensors:displacement"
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
    controller: open_loop_signal
    sample_time_s: 0.002
    kind: stepped_sine
    offset_v: 50.0
    frequency_hz: 1.0
    amplitudes_v: [20.0, 40.0, 70.0]
    periods_per_amplitude: 2
    start_s: 0.0
    io:
      sensor_channel: displacement
      command_channel: drive_voltage
      command_min: -20.0
      command_max: 120.0
