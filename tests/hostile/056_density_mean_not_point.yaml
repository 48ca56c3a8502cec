# exit: 2
# error: density.components.0.mean: expected a point [x, y]
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
density: {kind: gaussian_mixture, components: [{mean: 5, sigma: 1}]}
