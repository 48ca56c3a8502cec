# exit: 2
# error: density.weights: the density is zero everywhere
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
density: {kind: basis, centers: [[5, 5]], weights: [0], sigma: 1}
