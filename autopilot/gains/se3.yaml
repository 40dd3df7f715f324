se3:
  tuning:
    method: pso
    controller: se3
    plant: paper
    robust_plants:
    - full
    ceilings: true
    date: '2026-12-15T21:10:10Z'
    seed: 0
    workers: 1
    stages:
      inner:
        cost_before: 14.422
        cost_after: 7.84131
        iterations: 965
        evaluations: 28950
        stop_reason: patience
        wall_s: 634.09
        particle_steps_per_s: 678737
        effective_particle_steps_per_s: 684836
        pruned_fraction: 0.0089
        widened:
        - gain: pitch.ki
          side: lower
          from: 5.0
          to: 1.25
          after_iteration: 121
        - gain: yaw.kx
          side: upper
          from: 80.0
          to: 320.0
          after_iteration: 121
        - gain: yaw.ki
          side: lower
          from: 2.5
          to: 0.625
          after_iteration: 121
        - gain: z.ki
          side: upper
          from: 12.0
          to: 48.0
          after_iteration: 824
        - gain: roll.kv
          side: lower
          from: 9.0
          to: 2.25
          after_iteration: 824
        - gain: roll.ki
          side: lower
          from: 5.0
          to: 1.25
          after_iteration: 824
        - gain: pitch.kv
          side: lower
          from: 9.0
          to: 2.25
          after_iteration: 824
        - gain: pitch.ki
          side: lower
          from: 1.25
          to: 0.3125
          after_iteration: 824
        - gain: yaw.kv
          side: upper
          from: 24.0
          to: 96.0
          after_iteration: 824
        - gain: yaw.ki
          side: lower
          from: 0.625
          to: 0.15625
          after_iteration: 824
        at_bound: []
      outer:
        cost_before: 21.991
        cost_after: 3.08537
        iterations: 2067
        evaluations: 62010
        stop_reason: patience
        wall_s: 1190.26
        particle_steps_per_s: 682871
        effective_particle_steps_per_s: 781468
        pruned_fraction: 0.1262
        widened:
        - gain: x.ki
          side: lower
          from: 0.25
          to: 0.0625
          after_iteration: 66
        - gain: y.ki
          side: lower
          from: 0.25
          to: 0.0625
          after_iteration: 66
        - gain: x.ki
          side: lower
          from: 0.0625
          to: 0.015625
          after_iteration: 810
        - gain: y.kx
          side: upper
          from: 8.0
          to: 32.0
          after_iteration: 810
        - gain: y.ki
          side: lower
          from: 0.0625
          to: 0.015625
          after_iteration: 810
        - gain: x.ki
          side: lower
          from: 0.015625
          to: 0.00390625
          after_iteration: 1167
        - gain: y.ki
          side: lower
          from: 0.015625
          to: 0.00390625
          after_iteration: 1167
        - gain: x.ki
          side: lower
          from: 0.00390625
          to: 0.000976562
          after_iteration: 1905
        - gain: y.ki
          side: lower
          from: 0.00390625
          to: 0.000976562
          after_iteration: 1905
        at_bound: []
    particle_steps_per_s: 681434
    pso:
      swarm_size: 30
      max_iterations: 1000
      c1: 2.0
      c2: 2.0
      w_max: 0.9
      w_min: 0.4
      velocity_clamp_fraction: 0.2
      boundary: reflect
      patience: 50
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
    max_widenings: 4
    at_bound: []
    seed_study:
      seeds:
      - 0
      - 1
      - 2
      - 3
      - 4
      best_seed: 0
      none_accepted: false
      rejected:
        1:
        - 'paper: the step to (-7, 7, 8 m) ends 0.18 m off'
      total_cost:
        0: 10.9267
        1: 13.6992
        2: 11.5273
        3: 11.5105
        4: 12.3975
      cost_after:
        inner:
          0: 7.84131
          1: 7.74194
          2: 7.91017
          3: 7.94934
          4: 7.80705
        outer:
          0: 3.08537
          1: 5.95729
          2: 3.61715
          3: 3.56111
          4: 4.5905
      cost_spread:
        inner:
          min: 7.74194
          median: 7.84131
          max: 7.94934
        outer:
          min: 3.08537
          median: 3.61715
          max: 5.95729
      gains:
        z.kx:
          min: 30.6436
          median: 30.8716
          max: 31.0651
          max_over_min: 1.01375
          best: 30.8716
        z.kv:
          min: 7.71294
          median: 7.92402
          max: 8.01532
          max_over_min: 1.0392
          best: 8.01532
        z.ki:
          min: 35.2586
          median: 39.4228
          max: 41.8054
          max_over_min: 1.18568
          best: 38.7974
        roll.kx:
          min: 175.184
          median: 175.664
          max: 178.579
          max_over_min: 1.01938
          best: 175.201
        roll.kv:
          min: 7.77319
          median: 8.52599
          max: 8.795
          max_over_min: 1.13145
          best: 8.795
        roll.ki:
          min: 1.25034
          median: 5.08628
          max: 8.39194
          max_over_min: 6.71173
          best: 7.13754
        pitch.kx:
          min: 128.519
          median: 172.024
          max: 196.593
          max_over_min: 1.52968
          best: 128.519
        pitch.kv:
          min: 22.0914
          median: 32.5572
          max: 35.9965
          max_over_min: 1.62943
          best: 32.5572
        pitch.ki:
          min: 1.25004
          median: 2.61697
          max: 6.40566
          max_over_min: 5.12436
          best: 2.29073
        yaw.kx:
          min: 76.4369
          median: 91.0548
          max: 257.201
          max_over_min: 3.36488
          best: 257.201
        yaw.kv:
          min: 18.4569
          median: 23.2097
          max: 93.9609
          max_over_min: 5.09083
          best: 93.9609
        yaw.ki:
          min: 0.2572
          median: 0.632885
          max: 0.796118
          max_over_min: 3.09533
          best: 0.2572
        x.kx:
          min: 5.78314
          median: 6.14106
          max: 7.67945
          max_over_min: 1.3279
          best: 5.78314
        x.kv:
          min: 3.86703
          median: 3.97882
          max: 4.68538
          max_over_min: 1.21162
          best: 3.86703
        x.ki:
          min: 0.0010706
          median: 0.0166294
          max: 0.0660786
          max_over_min: 61.7211
          best: 0.0010706
        y.kx:
          min: 6.86804
          median: 7.57575
          max: 12.4798
          max_over_min: 1.81708
          best: 6.86804
        y.kv:
          min: 4.32833
          median: 4.72755
          max: 6.5352
          max_over_min: 1.50987
          best: 4.32833
        y.ki:
          min: 0.00104989
          median: 0.0170195
          max: 0.257246
          max_over_min: 245.022
          best: 0.00104989
      at_bound:
        0: []
        1: []
        2: []
        3: []
        4: []
  x:
    kx: 5.78314
    kv: 3.86703
    ki: 0.0010706
  y:
    kx: 6.86804
    kv: 4.32833
    ki: 0.00104989
  z:
    kx: 30.8716
    kv: 8.01532
    ki: 38.7974
  roll:
    kx: 175.201
    kv: 8.795
    ki: 7.13754
  pitch:
    kx: 128.519
    kv: 32.5572
    ki: 2.29073
  yaw:
    kx: 257.201
    kv: 93.9609
    ki: 0.2572
