# exit: 2
# error: agents.0.gains.k: must be positive, got -1
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
    gains: {k: -1}
