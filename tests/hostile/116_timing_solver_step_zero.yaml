# exit: 2
# error: timing.solver_step: must be positive, got 0
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
timing: {solver_step: 0}
