pid:
  tuning:
    method: pso
    controller: pid
    plant: paper
    robust_plants:
    - full
    ceilings: true
    date: '2026-12-15T21:07:05Z'
    seed: 1
    workers: 1
    stages:
      inner:
        cost_before: 14.471
        cost_after: 5.3558
        iterations: 3857
        evaluations: 115710
        stop_reason: patience
        wall_s: 1017.21
        particle_steps_per_s: 1630593
        effective_particle_steps_per_s: 1706283
        pruned_fraction: 0.0444
        widened:
        - gain: z.ki
          side: upper
          from: 12.0
          to: 48.0
          after_iteration: 756
        - gain: roll.ki
          side: lower
          from: 5.0
          to: 1.25
          after_iteration: 756
        - gain: roll.kd
          side: lower
          from: 9.0
          to: 2.25
          after_iteration: 756
        - gain: pitch.ki
          side: lower
          from: 5.0
          to: 1.25
          after_iteration: 756
        - gain: pitch.kd
          side: lower
          from: 9.0
          to: 2.25
          after_iteration: 756
        - gain: yaw.kp
          side: upper
          from: 80.0
          to: 320.0
          after_iteration: 756
        - gain: yaw.ki
          side: lower
          from: 2.5
          to: 0.625
          after_iteration: 756
        - gain: z.kp
          side: upper
          from: 32.0
          to: 128.0
          after_iteration: 1756
        - gain: roll.ki
          side: lower
          from: 1.25
          to: 0.3125
          after_iteration: 1756
        - gain: roll.kd
          side: upper
          from: 36.0
          to: 144.0
          after_iteration: 1756
        - gain: pitch.ki
          side: lower
          from: 1.25
          to: 0.3125
          after_iteration: 1756
        - gain: yaw.ki
          side: lower
          from: 0.625
          to: 0.15625
          after_iteration: 1756
        - gain: z.ki
          side: upper
          from: 48.0
          to: 192.0
          after_iteration: 2756
        - gain: yaw.ki
          side: lower
          from: 0.15625
          to: 0.0390625
          after_iteration: 2756
        - gain: z.ki
          side: upper
          from: 192.0
          to: 768.0
          after_iteration: 3756
        - gain: z.kd
          side: upper
          from: 16.0
          to: 64.0
          after_iteration: 3756
        - gain: roll.ki
          side: lower
          from: 0.3125
          to: 0.078125
          after_iteration: 3756
        - gain: yaw.ki
          side: lower
          from: 0.0390625
          to: 0.00976562
          after_iteration: 3756
        at_bound: []
      outer:
        cost_before: 19.3232
        cost_after: 3.72024
        iterations: 2782
        evaluations: 83460
        stop_reason: patience
        wall_s: 688.12
        particle_steps_per_s: 1509452
        effective_particle_steps_per_s: 1819317
        pruned_fraction: 0.1703
        widened:
        - gain: x.ki
          side: lower
          from: 0.25
          to: 0.0625
          after_iteration: 300
        - gain: y.ki
          side: lower
          from: 0.25
          to: 0.0625
          after_iteration: 300
        - gain: x.ki
          side: lower
          from: 0.0625
          to: 0.015625
          after_iteration: 961
        - gain: y.ki
          side: lower
          from: 0.0625
          to: 0.015625
          after_iteration: 961
        - gain: x.ki
          side: lower
          from: 0.015625
          to: 0.00390625
          after_iteration: 1822
        - gain: y.ki
          side: lower
          from: 0.015625
          to: 0.00390625
          after_iteration: 1822
        - gain: x.ki
          side: lower
          from: 0.00390625
          to: 0.000976562
          after_iteration: 2609
        - gain: y.ki
          side: lower
          from: 0.00390625
          to: 0.000976562
          after_iteration: 2609
        at_bound: []
    particle_steps_per_s: 1581711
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
      best_seed: 1
      none_accepted: false
      rejected:
        0:
        - 'paper: the 1 m step is not settled after 10 s (0.422 m, 0.001 rad off)'
        3:
        - 'full: the 1 m step overshoots 0.53 m (at most 0.5)'
        - x.ki on its lower search bound (widenings)
        - y.ki on its lower search bound (widenings)
        4:
        - x.ki on its lower search bound (widenings)
        - y.ki on its lower search bound (widenings)
      total_cost:
        0: 10.3071
        1: 9.07604
        2: 10.4965
        3: 9.08007
        4: 9.81901
      cost_after:
        inner:
          0: 5.76022
          1: 5.3558
          2: 6.05622
          3: 5.53719
          4: 5.49973
        outer:
          0: 4.54688
          1: 3.72024
          2: 4.44025
          3: 3.54288
          4: 4.31928
      cost_spread:
        inner:
          min: 5.3558
          median: 5.53719
          max: 6.05622
        outer:
          min: 3.54288
          median: 4.31928
          max: 4.54688
      gains:
        z.kp:
          min: 45.6236
          median: 48.6808
          max: 50.1446
          max_over_min: 1.09909
          best: 47.8688
        z.ki:
          min: 45.3701
          median: 47.9844
          max: 191.521
          max_over_min: 4.2213
          best: 191.521
        z.kd:
          min: 15.2075
          median: 15.6285
          max: 15.9801
          max_over_min: 1.0508
          best: 15.9686
        roll.kp:
          min: 98.1542
          median: 113.654
          max: 173.745
          max_over_min: 1.77012
          best: 136.734
        roll.ki:
          min: 0.312554
          median: 0.552795
          max: 11.6217
          max_over_min: 37.183
          best: 0.312554
        roll.kd:
          min: 11.5381
          median: 28.1988
          max: 53.9863
          max_over_min: 4.67896
          best: 44.034
        pitch.kp:
          min: 77.0907
          median: 172.359
          max: 187.648
          max_over_min: 2.43412
          best: 172.359
        pitch.ki:
          min: 1.64868
          median: 7.6488
          max: 12.6768
          max_over_min: 7.68906
          best: 7.6488
        pitch.kd:
          min: 7.56734
          median: 8.38447
          max: 8.88866
          max_over_min: 1.17461
          best: 8.83916
        yaw.kp:
          min: 23.4298
          median: 54.2025
          max: 113.991
          max_over_min: 4.86521
          best: 26.3788
        yaw.ki:
          min: 0.0390825
          median: 0.162711
          max: 0.674004
          max_over_min: 17.2457
          best: 0.0390825
        yaw.kd:
          min: 12.6374
          median: 20.2362
          max: 58.6002
          max_over_min: 4.63705
          best: 12.6374
        x.kp:
          min: 4.33584
          median: 4.74707
          max: 5.71658
          max_over_min: 1.31845
          best: 5.65833
        x.ki:
          min: 0.000976563
          median: 0.00233549
          max: 0.00410642
          max_over_min: 4.20497
          best: 0.00131438
        x.kd:
          min: 3.22368
          median: 3.57762
          max: 4.73281
          max_over_min: 1.46814
          best: 4.55183
        y.kp:
          min: 4.33185
          median: 4.78825
          max: 4.84449
          max_over_min: 1.11834
          best: 4.42496
        y.ki:
          min: 0.000976563
          median: 0.00129307
          max: 0.0042992
          max_over_min: 4.40238
          best: 0.00101783
        y.kd:
          min: 3.39519
          median: 3.69499
          max: 3.88844
          max_over_min: 1.14528
          best: 3.39519
      at_bound:
        0: []
        1: []
        2: []
        3:
        - x.ki
        - y.ki
        4:
        - x.ki
        - y.ki
  x:
    kp: 5.65833
    ki: 0.00131438
    kd: 4.55183
  y:
    kp: 4.42496
    ki: 0.00101783
    kd: 3.39519
  z:
    kp: 47.8688
    ki: 191.521
    kd: 15.9686
  roll:
    kp: 136.734
    ki: 0.312554
    kd: 44.034
  pitch:
    kp: 172.359
    ki: 7.6488
    kd: 8.83916
  yaw:
    kp: 26.3788
    ki: 0.0390825
    kd: 12.6374
