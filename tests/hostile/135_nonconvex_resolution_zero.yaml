# exit: 2
# error: nonconvex.resolution: must be positive, got 0
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
nonconvex: {resolution: 0}
