# exit: 2
# error: timing.stop_time: expected a number, got inf (float)
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
timing: {stop_time: .inf}
