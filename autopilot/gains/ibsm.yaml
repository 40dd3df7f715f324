ibsm:
  tuning: {method: hand, note: "triple-pole placement by hand; replaced by PSO gains"}
  x: {lambda: 2.25, c: 3.0, k1: 0.1, k2: 1.5}
  y: {lambda: 2.25, c: 3.0, k1: 0.1, k2: 1.5}
  z: {lambda: 9.0, c: 6.0, k1: 0.2, k2: 3.0}
  roll: {lambda: 36.0, c: 12.0, k1: 0.5, k2: 6.0}
  pitch: {lambda: 36.0, c: 12.0, k1: 0.5, k2: 6.0}
  yaw: {lambda: 25.0, c: 10.0, k1: 0.5, k2: 5.0}
