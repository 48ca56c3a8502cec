# exit: 2
# error: timing.tolerance: must be non-negative, got -0.001
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
timing: {tolerance: -1e-3}
