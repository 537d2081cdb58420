# The paper's case (paper-crane.yaml) made robust to the rope length (issue 15): one input for
# rope lengths 0.8-1.2 of nominal, the residual sway after the end bounded by 5 mm for every
# length of the range (on the linear model; verified on a dense grid, see README).
# The limits are enforced (a robust program always enforces the limits it is given).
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
  params: {length: [-20%, +20%]}   # relative to the nominal 1.316 m (or absolute: [1.05, 1.58])
  scenarios: 5                     # lengths spread evenly over the range
  objective: mean                  # of the scenarios' tracking costs (or worst)
  residual: 0.005                  # m: the load's largest distance from the last waypoint after the end
