# exit: 2
# error: density.components.0.mean: is required
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
density: {kind: gaussian_mixture, components: [{sigma: 1}]}
