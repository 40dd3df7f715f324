pid:
  tuning:
    method: pso
    controller: pid
    plant: paper
    robust_plants:
    - full
    date: '2026-12-13T08:51:32Z'
    seed: 0
    workers: 1
    stages:
      inner:
        cost_before: 16.8961
        cost_after: 12.4435
        iterations: 941
        evaluations: 28230
        stop_reason: patience
        wall_s: 451.56
        particle_steps_per_s: 937749
      outer:
        cost_before: 224.006
        cost_after: 16.1021
        iterations: 786
        evaluations: 23580
        stop_reason: patience
        wall_s: 331.45
        particle_steps_per_s: 1067120
    particle_steps_per_s: 992512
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
    kp: 3.9737
    ki: 0.25
    kd: 1.82368
  y:
    kp: 3.01189
    ki: 1.0
    kd: 1.75
  z:
    kp: 13.3048
    ki: 12.0
    kd: 4.54103
  roll:
    kp: 136.256
    ki: 5.0
    kd: 9.0
  pitch:
    kp: 75.9439
    ki: 5.0
    kd: 9.0
  yaw:
    kp: 80.0
    ki: 2.5
    kd: 23.0079
