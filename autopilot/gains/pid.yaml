pid:
  tuning:
    method: pso
    controller: pid
    plant: paper
    robust_plants:
    - full
    date: '2026-12-13T08:03:15Z'
    seed: 0
    workers: 1
    stages:
      inner:
        cost_before: 4.08121
        cost_after: 0.674672
        iterations: 1000
        evaluations: 30000
        stop_reason: max_iterations
        wall_s: 365.23
        particle_steps_per_s: 821398
      outer:
        cost_before: 179.467
        cost_after: 5.97483
        iterations: 783
        evaluations: 23490
        stop_reason: patience
        wall_s: 222.56
        particle_steps_per_s: 1055440
    particle_steps_per_s: 910015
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
    control_dt_s: 0.002
    bounds_overrides: {}
  x:
    kp: 2.82135
    ki: 0.1
    kd: 1.30748
  y:
    kp: 4.9393
    ki: 2.60724
    kd: 2.39589
  z:
    kp: 99.9999
    ki: 1.0
    kd: 18.8206
  roll:
    kp: 54.5894
    ki: 99.9999
    kd: 9.01619
  pitch:
    kp: 47.0616
    ki: 67.3347
    kd: 6.72103
  yaw:
    kp: 29.2341
    ki: 30.2837
    kd: 8.43018
