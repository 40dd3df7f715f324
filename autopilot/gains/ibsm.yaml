ibsm:
  tuning:
    method: pso
    controller: ibsm
    plant: paper
    robust_plants:
    - full
    date: '2026-12-13T08:14:19Z'
    seed: 0
    workers: 1
    stages:
      inner:
        cost_before: 0.922691
        cost_after: 0.259343
        iterations: 1000
        evaluations: 30000
        stop_reason: max_iterations
        wall_s: 320.66
        particle_steps_per_s: 935569
      outer:
        cost_before: 34.3792
        cost_after: 3.86813
        iterations: 1000
        evaluations: 30000
        stop_reason: max_iterations
        wall_s: 341.73
        particle_steps_per_s: 877886
    particle_steps_per_s: 905810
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
    lambda: 4.25282
    c: 1.55303
    k1: 0.229278
    k2: 0.427353
  y:
    lambda: 4.79388
    c: 3.78188
    k1: 3.24564
    k2: 0.202874
  z:
    lambda: 57.2482
    c: 4.1463
    k1: 9.3893
    k2: 18.5011
  roll:
    lambda: 85.5063
    c: 29.9976
    k1: 9.38133
    k2: 1.20057
  pitch:
    lambda: 36.6297
    c: 7.22283
    k1: 0.385183
    k2: 3.03785
  yaw:
    lambda: 76.5131
    c: 29.9994
    k1: 3.86216
    k2: 0.400045
