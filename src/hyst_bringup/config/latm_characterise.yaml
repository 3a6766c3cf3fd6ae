# Characterisation of the limited-angle torque motor (ja_nn paper, section
# 2.2): open loop, a 1 Hz current sine whose amplitude steps through 0.1,
# 0.2, 0.3, 0.4 and 0.5 A (the maximum current), five periods per amplitude,
# 0.1 ms sampling, at one emulated dispersion (backlash width, 0-50 mA).
# `hyst_characterise` runs it for the 11 dispersions 0, 5, ..., 50 mA, by
# default with the four lower levels staggered per dispersion over
# 0.03-0.4 A (`--amplitudes scenario` plays these levels everywhere).
# The plant's duration must cover the signal: amplitudes x periods / f.
# The summary's "error" is the encoder's quantisation error (true angle
# minus encoder reading): an open-loop run has no reference to track.
hyst_experiment:
  ros__parameters:
    description: "LATM characterisation: open-loop stepped-amplitude 1 Hz sine"
    analysis: characterisation
    clock_mode: lockstep
    launch_mode: composed
    executor: events
    tracking_reference: "/bench/truth:true_angle"
    tracking_output: "/bench/sensors:encoder_angle"
    tracking_unit: rad
    timeout_s: 1800.0

hyst_plant:
  ros__parameters:
    plant: latm
    sample_time_s: 0.0001
    duration_s: 25.0
    delay_samples: 1
    seed: 0
    noise_enabled: true
    backlash:
      width_a: 0.025

hyst_controller:
  ros__parameters:
    controller: open_loop_sine
    sample_time_s: 0.0001
    frequency_hz: 1.0
    amplitudes_a: [0.1, 0.2, 0.3, 0.4, 0.5]
    periods_per_amplitude: 5
    start_s: 0.0
    model:
      transconductance_a_per_v: 0.05
