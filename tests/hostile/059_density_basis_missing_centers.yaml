# exit: 2
# error: density.centers: is required for density kind 'basis'
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
density: {kind: basis, sigma: 1, weights: [1]}
