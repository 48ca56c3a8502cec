# exit: 2
# error: density.weights.1: expected a non-negative number, got -1 (int)
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
density: {kind: basis, centers: [[5, 5], [1, 1]], weights: [1, -1], sigma: 1}
