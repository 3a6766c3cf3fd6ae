# Example 1 of liu2014: force tracking on a fixed I-target measured by a load
# cell. l1 = 0.02 A, l2 = 10, xg = 0.4 mm, k = 7.73e-6 N m^2/A^2; a 0-200 N
# reference over 16 s with reversals at several levels (first- and
# higher-order reversal curves). Open-loop nonlinear current compensation;
# hysteresis compensation `none` here, `mnn` (the adaptive MNN fed by the load
# cell) with `hyst_experiment ... --compensation mnn`. The paper ignores the
# amplifier (ideal). The demand leads the reference by 1 ms (2 samples: one of
# computation delay, one of hold), so the load cell at t_k answers F_ref(t_k).
# gamma_w = 0.001 instead of the paper's 0.0006 (tuned on this profile, see
# docs/results/reluctance.md).
hyst_experiment:
  ros__parameters:
    description: "example-1 force tracking on a fixed target"
    analysis: force_tracking
    clock_mode: lockstep
    launch_mode: process
    tracking_reference: "/controller/internals:ref_force"
    tracking_output: "/bench/truth:actuator1_force"
    tracking_unit: N

hyst_plant:
  ros__parameters:
    plant: reluctance
    configuration: fixed_target
    sample_time_s: 0.0005
    duration_s: 16.0
    seed: 0
    noise_enabled: true
    amplifier:
      ideal: true
    hysteresis:
      l1: 0.02
      l2: 10.0
    actuator:
      k: 7.73e-6
      fixed_gap_m: 0.4e-3

hyst_controller:
  ros__parameters:
    controller: force
    compensation: none
    sample_time_s: 0.0005
    reference:
      times_s: [0.0, 4.0, 6.0, 7.0, 9.0, 10.4, 11.2, 11.6, 13.4, 14.0, 16.0]
      forces_n: [0.0, 200.0, 100.0, 150.0, 50.0, 120.0, 80.0, 100.0, 30.0, 60.0, 0.0]
      lead_s: 0.001
    model:
      gap_m: 0.4e-3
    mnn:
      hidden_units: 40
      gamma_w: 0.001
      gamma_v: 0.01
      force_scale_n: 200.0
      delay_samples: 2
      sensitivity_floor_n_a: 40.0
