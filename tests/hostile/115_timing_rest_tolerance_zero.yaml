# exit: 2
# error: timing.rest_tolerance: must be positive, got 0
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
timing: {rest_tolerance: 0}
