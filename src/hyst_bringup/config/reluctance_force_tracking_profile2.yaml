# Example 1 of liu2014 on a second reference profile (not used while choosing
# the parameters): other reversal levels, a hold at 180 N and ramps up to
# 100 N/s (the first profile has at most 50 N/s). Otherwise as
# reluctance_force_tracking: force tracking on a fixed I-target measured by a load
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
    description: "example-1 force tracking on a fixed target, second reference profile"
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
      times_s: [0.0, 3.0, 4.0, 5.5, 7.0, 8.0, 9.5, 11.0, 12.0, 13.5, 14.5, 16.0]
      forces_n: [0.0, 180.0, 180.0, 60.0, 140.0, 90.0, 170.0, 20.0, 110.0, 70.0, 120.0, 0.0]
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
