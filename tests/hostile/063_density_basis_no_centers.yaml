# exit: 2
# error: density.centers: needs at least one center
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
density: {kind: basis, centers: [], weights: [], sigma: 1}
