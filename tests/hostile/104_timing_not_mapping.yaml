# exit: 2
# error: timing: expected a mapping, got [0.05] (list)
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
timing: [0.05]
