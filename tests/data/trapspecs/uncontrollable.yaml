name: uncontrollable
model:
  type: linear
  states: [a, b]
  inputs: [u]
  A: [[-1, 0], [0, -1]]
  B: [[1], [0]]
  outputs: [b]
reference: {dt: 0.01, dwell: 1.0, waypoints: [[0], [0.5], [0]], speeds: 0.4}
weights: {mu1: 1.0e-3, mu2: 1.0e-3}
