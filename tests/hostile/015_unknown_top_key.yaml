# exit: 2
# error: timming: unknown key; did you mean 'timing'?
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
timming: {stop_time: 5}
