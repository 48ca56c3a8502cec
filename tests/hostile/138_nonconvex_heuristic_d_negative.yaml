# exit: 2
# error: nonconvex.heuristic.d: must be non-negative, got -2
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
nonconvex: {heuristic: {d: -2}}
