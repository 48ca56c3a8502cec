# exit: 2
# error: timing.stop_time: must be positive, got -5
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
timing: {stop_time: -5}
