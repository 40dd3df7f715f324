version: 1
name: survey_commands
description: >-
  The commands of a survey plan: heading, region of interest, spline legs, camera
  triggering, a servo, a circle, a repeated pass and a landing sequence for RTL
speed_m_s: 1.0
acceptance_radius_m: 0.2
items:
  - takeoff: {z: 5}
  - condition_yaw: {angle_deg: 90, rate_deg_s: 30}
  - roi: {x: 10, y: 5, z: 0}
  - waypoint: {x: 5, y: 0, z: 5}
  - roi_none: {}
  - command: {id: 206, param1: 2, param3: 1}
  - spline_waypoint: {x: 10, y: 0, z: 5}
  - spline_waypoint: {x: 10, y: 5, z: 5}
  - spline_waypoint: {x: 5, y: 5, z: 5}
  - command: {id: 206}
  - command: {id: 183, param1: 9, param2: 1900}
  - command: {id: 1000, param1: -90}
  - loiter_turns: {x: 5, y: 5, z: 5, turns: 1, radius_m: 2, clockwise: false}
  - jump: {item: 7, repeat: 1}
  - land_start: {}
  - waypoint: {x: 0, y: 5, z: 5}
  - land: {}
