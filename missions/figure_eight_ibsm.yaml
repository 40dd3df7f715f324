# Figure-eight track for the IBSM controller (paper, eq. 42):
#   x = 3 cos(0.004 pi t), y = 3 sin(0.008 pi t), z = 3, yaw = 0.
# One period is 2 pi / (0.004 pi) = 500 s.  The curve starts at (3, 0), so the vehicle
# first transits from above home to (3, 0, 3), then flies the eight once and lands there.
version: 1
name: figure_eight_ibsm
description: Figure-eight track for IBSM, eq. 42 of the paper (omega = 0.004 pi, 500 s)
speed_m_s: 1.0
acceptance_radius_m: 0.2
home: {lat_deg: 47.397742, lon_deg: 8.545594, alt_m: 488.0}
items:
  - takeoff: {z: 3}
  - lissajous:
      ax_m: 3
      ay_m: 3
      wx_rad_s: 0.012566370614359173  # 0.004 pi
      wy_rad_s: 0.025132741228718346  # 0.008 pi
      z: 3
      duration_s: 500                 # one period
      yaw_deg: 0
  - land: {}
