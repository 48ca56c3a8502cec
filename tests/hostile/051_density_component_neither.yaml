# exit: 2
# error: density.components.0: give exactly one of 'sigma' or 'cov'
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
density: {kind: gaussian_mixture, components: [{mean: [5, 5]}]}
