# exit: 2
# error: timing.comm_step: must be positive, got -0.05
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
timing: {comm_step: -0.05}
