ibsm:
  tuning:
    method: pso
    controller: ibsm
    plant: paper
    robust_plants:
    - full
    ceilings: true
    date: '2026-12-15T20:48:28Z'
    seed: 0
    workers: 1
    stages:
      inner:
        cost_before: 8.3693
        cost_after: 5.82774
        iterations: 866
        evaluations: 25980
        stop_reason: patience
        wall_s: 396.76
        particle_steps_per_s: 836230
        effective_particle_steps_per_s: 982200
        pruned_fraction: 0.1486
        widened: []
        at_bound: []
      outer:
        cost_before: 16.1411
        cost_after: 10.2719
        iterations: 309
        evaluations: 9270
        stop_reason: patience
        wall_s: 125.69
        particle_steps_per_s: 742458
        effective_particle_steps_per_s: 1106314
        pruned_fraction: 0.3289
        widened: []
        at_bound: []
    particle_steps_per_s: 813671
    pso:
      swarm_size: 30
      max_iterations: 1000
      c1: 2.0
      c2: 2.0
      w_max: 0.9
      w_min: 0.4
      velocity_clamp_fraction: 0.2
      boundary: reflect
      patience: 100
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
        - 'paper: the 1 m step overshoots 0.70 m (at most 0.5)'
        - 'full: the 1 m step overshoots 0.65 m (at most 0.5)'
        2:
        - 'paper: the 1 m step overshoots 0.68 m (at most 0.5)'
        - 'full: the 1 m step overshoots 0.65 m (at most 0.5)'
        - 'full: the step to (20, -20, 2 m) sags to 0.69 m'
        3:
        - 'full: the 1 m step overshoots 0.64 m (at most 0.5)'
      total_cost:
        0: 16.0996
        1: 16.3705
        2: 15.6313
        3: 16.4485
        4: 16.1223
      cost_after:
        inner:
          0: 5.82774
          1: 5.86406
          2: 5.66134
          3: 5.85682
          4: 5.83465
        outer:
          0: 10.2719
          1: 10.5064
          2: 9.96992
          3: 10.5917
          4: 10.2877
      cost_spread:
        inner:
          min: 5.66134
          median: 5.83465
          max: 5.86406
        outer:
          min: 9.96992
          median: 10.2877
          max: 10.5917
      gains:
        z.lambda:
          min: 10.5869
          median: 11.942
          max: 13.0655
          max_over_min: 1.23412
          best: 11.942
        z.c:
          min: 5.78343
          median: 6.64253
          max: 7.16766
          max_over_min: 1.23934
          best: 6.56274
        z.k1:
          min: 0.203588
          median: 0.268586
          max: 0.368685
          max_over_min: 1.81094
          best: 0.203588
        z.k2:
          min: 4.57593
          median: 5.56561
          max: 5.80892
          max_over_min: 1.26945
          best: 5.56561
        roll.lambda:
          min: 39.1423
          median: 46.4011
          max: 59.4874
          max_over_min: 1.51977
          best: 59.4874
        roll.c:
          min: 10.0982
          median: 11.0753
          max: 16.7825
          max_over_min: 1.66193
          best: 16.7825
        roll.k1:
          min: 0.368935
          median: 0.619493
          max: 2.89082
          max_over_min: 7.83558
          best: 0.645987
        roll.k2:
          min: 8.42572
          median: 10.6489
          max: 11.3861
          max_over_min: 1.35135
          best: 8.42572
        pitch.lambda:
          min: 23.2227
          median: 34.6861
          max: 71.9836
          max_over_min: 3.09971
          best: 48.7345
        pitch.c:
          min: 4.04508
          median: 17.123
          max: 21.9976
          max_over_min: 5.43811
          best: 21.7765
        pitch.k1:
          min: 0.307284
          median: 0.35233
          max: 0.429975
          max_over_min: 1.39928
          best: 0.429975
        pitch.k2:
          min: 2.77164
          median: 4.05488
          max: 7.80482
          max_over_min: 2.81596
          best: 4.0074
        yaw.lambda:
          min: 3.588
          median: 5.45709
          max: 7.62856
          max_over_min: 2.12613
          best: 7.62856
        yaw.c:
          min: 3.51279
          median: 4.49289
          max: 6.63678
          max_over_min: 1.88932
          best: 4.49289
        yaw.k1:
          min: 0.145415
          median: 0.192821
          max: 0.233937
          max_over_min: 1.60875
          best: 0.233937
        yaw.k2:
          min: 1.79575
          median: 3.19783
          max: 3.87409
          max_over_min: 2.15737
          best: 1.79575
        x.lambda:
          min: 1.3175
          median: 1.60278
          max: 2.84352
          max_over_min: 2.15827
          best: 1.3175
        x.c:
          min: 2.82744
          median: 3.00422
          max: 3.28903
          max_over_min: 1.16325
          best: 2.82744
        x.k1:
          min: 0.0501114
          median: 0.094611
          max: 0.111414
          max_over_min: 2.22333
          best: 0.094611
        x.k2:
          min: 1.65427
          median: 1.71974
          max: 2.0536
          max_over_min: 1.24139
          best: 2.0536
        y.lambda:
          min: 2.20579
          median: 2.70169
          max: 2.84272
          max_over_min: 1.28875
          best: 2.71218
        y.c:
          min: 2.10589
          median: 2.65162
          max: 2.95266
          max_over_min: 1.4021
          best: 2.95266
        y.k1:
          min: 0.149442
          median: 0.176702
          max: 0.199488
          max_over_min: 1.33489
          best: 0.176702
        y.k2:
          min: 0.780884
          median: 1.55553
          max: 1.97745
          max_over_min: 2.53232
          best: 1.55553
      at_bound:
        0: []
        1: []
        2: []
        3: []
        4: []
  x:
    lambda: 1.3175
    c: 2.82744
    k1: 0.094611
    k2: 2.0536
  y:
    lambda: 2.71218
    c: 2.95266
    k1: 0.176702
    k2: 1.55553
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
