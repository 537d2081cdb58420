# The paper's path while lowering the load from z = 2.0 m to 1.2 m (rope 1.0 m -> 1.8 m).
name: crane3d-hoist
model:
  type: crane3d
  params: {height: 3.0, mass: 0.419, damping: 0.0, gravity: 9.81}
reference:
  dt: 0.01
  dwell: [1.5, 1.5]
  waypoints: [[0, 0, 2.0], [0.30, 0, 1.8], [0.32, 0.16, 1.6], [0.02, 0.16, 1.4], [0, 0, 1.2]]
  speeds: [0.25, 0.2, 0.25, 0.2]
weights: {mu1: 0.5e-3, mu2: 0.5e-3}
limits:
  velocity: {l: 0.3}
  acceleration: {l: 1.0}
  jerk: {l: 10.0}
  position: {l: [0.5, 2.5]}
