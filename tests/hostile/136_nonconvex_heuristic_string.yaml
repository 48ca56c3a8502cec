# exit: 2
# error: nonconvex.heuristic: expected a mapping or true or false, got 'on' (str)
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
nonconvex: {heuristic: 'on'}
