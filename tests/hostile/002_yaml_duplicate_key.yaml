# exit: 2
# error: duplicate key 'timing'
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
timing: {comm_step: 0.1}
timing: {comm_step: 0.2}
