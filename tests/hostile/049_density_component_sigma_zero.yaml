# exit: 2
# error: density.components.0.sigma: must be positive, got 0
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
density: {kind: gaussian_mixture, components: [{mean: [5, 5], sigma: 0}]}
