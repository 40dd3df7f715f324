pid:
  tuning:
    method: pso
    controller: pid
    plant: paper
    robust_plants:
    - full
    ceilings: true
    date: '2026-12-13T10:59:01Z'
    seed: 0
    workers: 1
    stages:
      inner:
        cost_before: 14.471
        cost_after: 10.1113
        iterations: 815
        evaluations: 24450
        stop_reason: patience
        wall_s: 103.85
        particle_steps_per_s: 3524510
        effective_particle_steps_per_s: 3531677
        pruned_fraction: 0.002
      outer:
        cost_before: 23.2094
        cost_after: 9.37852
        iterations: 671
        evaluations: 20130
        stop_reason: patience
        wall_s: 81.44
        particle_steps_per_s: 3565442
        effective_particle_steps_per_s: 3707528
        pruned_fraction: 0.0383
    particle_steps_per_s: 3542502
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
    kp: 7.12645
    ki: 0.25
    kd: 4.22513
  y:
    kp: 8.0
    ki: 0.25
    kd: 4.79843
  z:
    kp: 13.5831
    ki: 12.0
    kd: 4.56244
  roll:
    kp: 99.1261
    ki: 5.0
    kd: 9.0
  pitch:
    kp: 88.1262
    ki: 5.0
    kd: 9.0
  yaw:
    kp: 80.0
    ki: 2.5
    kd: 16.3796
