# Example 2 of liu2014: a one-axis stage between two EI reluctance actuators.
# A jerk-limited 350 um move (10 mm/s, 1 m/s^2, 200 m/s^3) starting at 50 ms,
# 10 kg stage, 0.5 ms sampling, bias force 15 N on both actuators, 1 nm
# encoder, noisy accelerometer; baseline PID with acceleration feedforward
# and the nonlinear current compensator; hysteresis compensation `none` here,
# `mnn` (one adaptive MNN per actuator, fed by m_hat * accelerometer) with
# `hyst_experiment ... --compensation mnn`; gamma_w = 0.001 as in example 1.
# A ROS 2 params file: every node reads its own section.
hyst_experiment:
  ros__parameters:
    description: "example-2 stage move"
    analysis: stage_move
    clock_mode: lockstep
    launch_mode: process
    tracking_reference: "/controller/internals:ref_position"
    tracking_output: "/bench/truth:true_position"
    tracking_unit: m

hyst_plant:
  ros__parameters:
    plant: reluctance
    configuration: stage
    sample_time_s: 0.0005
    duration_s: 0.4
    substeps: 10
    delay_samples: 1
    seed: 0
    noise_enabled: true
    hysteresis:
      l1: 0.02
      l2: 10.0
    actuator:
      k: 7.73e-6
      gap1_0_m: 400.0e-6
      gap2_0_m: 50.0e-6
    stage:
      mass_kg: 10.0

hyst_controller:
  ros__parameters:
    controller: stage
    compensation: none
    sample_time_s: 0.0005
    setpoint:
      distance_m: 350.0e-6
      v_max_m_s: 0.01
      a_max_m_s2: 1.0
      j_max_m_s3: 200.0
      t_start_s: 0.05
    allocation:
      bias_force_n: 15.0
    mnn:
      hidden_units: 40
      gamma_w: 0.001
      gamma_v: 0.01
      force_scale_n: 200.0
      delay_samples: 2
      sensitivity_floor_n_a: 40.0
