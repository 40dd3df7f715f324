ibsm:
  tuning:
    method: pso
    controller: ibsm
    plant: paper
    robust_plants:
    - full
    ceilings: true
    date: '2026-12-13T10:55:55Z'
    seed: 0
    workers: 1
    stages:
      inner:
        cost_before: 8.3693
        cost_after: 5.82774
        iterations: 961
        evaluations: 28830
        stop_reason: patience
        wall_s: 92.0
        particle_steps_per_s: 4002216
        effective_particle_steps_per_s: 4700755
        pruned_fraction: 0.1486
      outer:
        cost_before: 16.1411
        cost_after: 10.2088
        iterations: 1000
        evaluations: 30000
        stop_reason: max_iterations
        wall_s: 115.17
        particle_steps_per_s: 3184762
        effective_particle_steps_per_s: 3907384
        pruned_fraction: 0.1849
    particle_steps_per_s: 3547774
    pso:
      swarm_size: 30
      max_iterations: 1000
      c1: 2.0
      c2: 2.0
      w_max: 0.9
      w_min: 0.4
      velocity_clamp_fraction: 0.2
      boundary: reflect
      patience: 200
      min_improvement: 1.0e-06
    steps:
      hover_alt_m: 5.0
      alt_step_m: 1.0
      roll_step_rad: 0.1
      pitch_step_rad: 0.1
      yaw_step_rad: 0.2
      x_step_m: 1.0
      y_step_m: 1.0
      duration_s: 10.0
      penalty: 1000000.0
    control:
      acc_feedforward: true
      boundary_width: 1.0
      integral_limit_pos_m_s2: 3.0
      integral_limit_att_rad_s2: 5.0
      tilt_accel_max_rad_s2: 6.0
      tilt_rate_max_rad_s: 3.0
      tilt_input_tc_s: 0.15
      leash_xy_m: 2.0
      leash_z_m: 2.0
      ground_idle_thrust_fraction: 0.5
    control_dt_s: 0.002
    bounds_overrides: {}
  x:
    lambda: 1.32605
    c: 2.82458
    k1: 0.0503461
    k2: 2.04613
  y:
    lambda: 2.86486
    c: 2.99574
    k1: 0.199995
    k2: 1.51285
  z:
    lambda: 11.942
    c: 6.56274
    k1: 0.203588
    k2: 5.56561
  roll:
    lambda: 59.4874
    c: 16.7825
    k1: 0.645987
    k2: 8.42572
  pitch:
    lambda: 48.7345
    c: 21.7765
    k1: 0.429975
    k2: 4.0074
  yaw:
    lambda: 7.62856
    c: 4.49289
    k1: 0.233937
    k2: 1.79575
