pid:
  tuning: {method: hand, note: "pole placement by hand; replaced by PSO gains"}
  x: {kp: 4.0, ki: 0.5, kd: 3.5}
  y: {kp: 4.0, ki: 0.5, kd: 3.5}
  z: {kp: 16.0, ki: 6.0, kd: 8.0}
  roll: {kp: 100.0, ki: 10.0, kd: 18.0}
  pitch: {kp: 100.0, ki: 10.0, kd: 18.0}
  yaw: {kp: 40.0, ki: 5.0, kd: 12.0}
