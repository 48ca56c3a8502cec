# exit: 2
# error: timing.outer_period: must be a whole multiple of timing.comm_step (0.05), got 0.07
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
timing: {comm_step: 0.05, outer_period: 0.07}
