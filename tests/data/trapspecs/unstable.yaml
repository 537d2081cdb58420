name: unstable
model:
  type: linear
  states: [x, v]
  inputs: [u]
  A: [[0, 1], [2.0, -0.5]]
  B: [[0], [1]]
  outputs: [x]
reference: {dt: 0.01, dwell: 1.0, waypoints: [[0], [0.5], [0.2]], speeds: 0.4}
weights: {mu1: 1.0e-3, mu2: 1.0e-3}
