# exit: 2
# error: density.weights: has 1 entries for 2 centers
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
density: {kind: basis, centers: [[5, 5], [1, 1]], weights: [1], sigma: 1}
