# exit: 2
# error: density.components: a gaussian_mixture needs at least one component
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
density: {kind: gaussian_mixture}
