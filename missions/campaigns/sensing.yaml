# Ideal against realistic sensing: PID, IBSM and SE(3) on the paper's four tracks, both
# plants, flown once on the true state and once on the EKF's estimate from the modelled
# IMU, GPS, barometer and compass, in mean winds of 0, 4 and 8 m/s (gusts 30 % of it,
# direction uniform per seed), nominal mass.  20 seeds: each summary cell (controller x
# plant x sensors x wind, the four missions pooled) holds 80 flights.  2,880 flights:
# about 17 CPU-minutes (realistic flights cost ~3x ideal), so about 10 minutes on 2
# workers of two free cores (18 minutes while other jobs shared them, docs/campaigns.md).
#
#   autopilot campaign missions/campaigns/sensing.yaml --workers 2 --out campaign-sensing
version: 1
name: sensing
description: PID vs IBSM vs SE(3) on ideal and realistic sensing, four paper missions, both plants
missions:
  - ../point_to_point.yaml
  - ../square.yaml
  - ../figure_eight_pid.yaml
  - ../figure_eight_ibsm.yaml
controllers: [pid, ibsm, se3]
plants: [paper, full]
sensors: [ideal, realistic]
wind_m_s: [0, 4, 8]
mass_scale: [1.0]
inertia_scale: [1.0]
seeds: 20
