# exit: 2
# error: density.components.0.cov: must be positive definite
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
density: {kind: gaussian_mixture, components: [{mean: [5, 5], cov: [[1, 2], [2, 1]]}]}
