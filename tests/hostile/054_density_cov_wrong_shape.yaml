# exit: 2
# error: density.components.0.cov: expected a 2x2 matrix
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
density: {kind: gaussian_mixture, components: [{mean: [5, 5], cov: [1, 2, 3]}]}
