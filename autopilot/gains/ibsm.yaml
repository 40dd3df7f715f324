ibsm:
  tuning: {method: hand, note: "triple-pole placement by hand; kept: PSO candidates overshot the full-plant step test (tests/test_control.py), see README"}
  x: {lambda: 1.44, c: 2.4, k1: 0.1, k2: 1.2}
  y: {lambda: 1.44, c: 2.4, k1: 0.1, k2: 1.2}
  z: {lambda: 9.0, c: 6.0, k1: 0.2, k2: 3.0}
  roll: {lambda: 36.0, c: 12.0, k1: 0.5, k2: 6.0}
  pitch: {lambda: 36.0, c: 12.0, k1: 0.5, k2: 6.0}
  yaw: {lambda: 4.0, c: 4.0, k1: 0.2, k2: 2.0}
