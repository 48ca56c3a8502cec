# exit: 2
# error: density.value: must be positive, got 0
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
density: {kind: uniform, value: 0}
