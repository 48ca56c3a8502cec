# exit: 2
# error: density.kind: expected one of uniform, gaussian_mixture, basis, got 'gaussian'
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
density: {kind: gaussian}
