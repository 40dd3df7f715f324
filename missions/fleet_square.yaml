# Three tri-copters on the paper's square (Table 3), 10 s apart. Each mission is relative
# to its own vehicle's home: give the vehicles different homes (autopilot --count 3 or
# --home) to keep them apart. Fly it with: gcs fly missions/fleet_square.yaml
version: 1
name: fleet_square
description: Three vehicles on the square track, 10 s between starts
vehicles:
  - {sysid: 1, mission: square.yaml}
  - {sysid: 2, mission: square.yaml, start_offset_s: 10}
  - {sysid: 3, mission: square.yaml, start_offset_s: 20}
