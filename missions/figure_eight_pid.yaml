# Figure-eight track for the PID controller (paper, eq. 41):
#   x = 3 cos(0.025 pi t), y = 3 sin(0.05 pi t), z = 3, yaw = 0.
# One period is 2 pi / (0.025 pi) = 80 s.  The curve starts at (3, 0), so the vehicle
# first transits from above home to (3, 0, 3), then flies the eight once and lands there.
version: 1
name: figure_eight_pid
description: Figure-eight track for PID, eq. 41 of the paper (omega = 0.025 pi, 80 s)
speed_m_s: 1.0
acceptance_radius_m: 0.2
home: {lat_deg: 47.397742, lon_deg: 8.545594, alt_m: 488.0}
items:
  - takeoff: {z: 3}
  - lissajous:
      ax_m: 3
      ay_m: 3
      wx_rad_s: 0.07853981633974483   # 0.025 pi
      wy_rad_s: 0.15707963267948966   # 0.05 pi
      z: 3
      duration_s: 80                  # one period
      yaw_deg: 0
  - land: {}
