# exit: 2
# error: agents.0.gains.k2: expected a number, got 'fast' (str)
agents:
  - kind: double_integrator
    positions: [[1, 1], [2, 2]]
    gains: {k2: fast}
