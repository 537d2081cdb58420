name: paper-crane-robust
model:
  type: crane2d
  params: {length: 1.316, mass: 0.419, damping: 0.0, gravity: 9.81}
reference:
  dt: 0.01
  dwell: [1.5, 1.5]
  waypoints: [[0, 0], [0.30, 0], [0.32, 0.16], [0.02, 0.16], [0, 0]]
  speeds: [0.25, 0.2, 0.25, 0.2]
weights: {mu1: 0.5e-3, mu2: 0.5e-3}
limits: {velocity: 1.0, acceleration: 8.0}
robust:
  params: {length: ["-20%", "+20%"]}
  scenarios: 5
  residual: 0.005
