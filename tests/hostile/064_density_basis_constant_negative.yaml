# exit: 2
# error: density.constant: must be non-negative
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
density: {kind: basis, centers: [[5, 5]], weights: [1], sigma: 1, constant: -0.5}
