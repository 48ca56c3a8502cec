# exit: 2
# error: density.sigma: not used by density kind 'uniform'
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
density: {kind: uniform, sigma: 1.0}
