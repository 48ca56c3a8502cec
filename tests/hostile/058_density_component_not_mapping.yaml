# exit: 2
# error: density.components.0: expected a mapping
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
density: {kind: gaussian_mixture, components: [[5, 5]]}
