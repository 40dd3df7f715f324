# Point-to-point track (paper, Table 2): take off to 5 m at (0, 0), fly to (5, 5, 5), land.
# The paper flies raw step setpoints; add `step: true` to the waypoint to reproduce that.
version: 1
name: point_to_point
description: Point-to-point track, Table 2 of the paper
speed_m_s: 1.0
acceptance_radius_m: 0.2
home: {lat_deg: 47.397742, lon_deg: 8.545594, alt_m: 488.0}
items:
  - takeoff: {z: 5}                 # (0, 0, 0) -> (0, 0, 5)
  - waypoint: {x: 5, y: 5, z: 5}    # (0, 0, 5) -> (5, 5, 5)
  - land: {}                        # (5, 5, 5) -> (5, 5, 0)
