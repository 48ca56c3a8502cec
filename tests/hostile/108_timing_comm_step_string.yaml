# exit: 2
# error: timing.comm_step: expected a number, got 'fast' (str)
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
timing: {comm_step: fast}
