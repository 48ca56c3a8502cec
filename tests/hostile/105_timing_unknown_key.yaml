# exit: 2
# error: timing.comm_stp: unknown key; did you mean 'comm_step'?
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
timing: {comm_stp: 0.1}
