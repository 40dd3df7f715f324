# Square track (paper, Table 3): take off to 5 m, fly a 5 m square, return, land.
# The paper flies raw step setpoints; add `step: true` to the waypoints to reproduce that.
version: 1
name: square
description: Square track, Table 3 of the paper
speed_m_s: 1.0
acceptance_radius_m: 0.2
home: {lat_deg: 47.397742, lon_deg: 8.545594, alt_m: 488.0}
items:
  - takeoff: {z: 5}                 # (0, 0, 0) -> (0, 0, 5)
  - waypoint: {x: 5, y: 0, z: 5}    # (0, 0, 5) -> (5, 0, 5)
  - waypoint: {x: 5, y: 5, z: 5}    # (5, 0, 5) -> (5, 5, 5)
  - waypoint: {x: 0, y: 5, z: 5}    # (5, 5, 5) -> (0, 5, 5)
  - waypoint: {x: 0, y: 0, z: 5}    # (0, 5, 5) -> (0, 0, 5)
  - land: {}                        # (0, 0, 5) -> (0, 0, 0)
