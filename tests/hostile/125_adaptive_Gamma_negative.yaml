# exit: 2
# error: adaptive.Gamma: expected a positive number, got -0.01
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
density: {kind: basis, centers: [[2, 2], [8, 8]], weights: [10, 0.5], sigma: 1.8}
adaptive: {Gamma: -0.01}
