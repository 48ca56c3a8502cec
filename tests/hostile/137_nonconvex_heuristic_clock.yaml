# exit: 2
# error: nonconvex.heuristic.clock: expected one of seconds, iterations, got 'minutes'
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
nonconvex: {heuristic: {clock: minutes}}
